# Stability stress tests (issue 7, docs/robustness.md): tiny Moys mills (a few hundred balls,
# --set overrides) pushed to the stability limit and past it, to 200 % of critical speed, 50 %
# filling and a 10:1 size ratio; the kill -9 test of a whole `millwear run`. Longer stress runs
# are in bench/ (bench/scripts/soak.sh).
mw_add_test(NAME test_stability SOURCES test_stability.cpp LIBS mw::sim RANKS 1 2
            LABELS stress TIMEOUT 300)
mw_add_test(NAME test_stress_scenes SOURCES test_scenes.cpp LIBS mw::sim RANKS 1
            LABELS stress TIMEOUT 300)

set(EXPECT ${PROJECT_SOURCE_DIR}/tests/support/expect.sh)
set(MOYS ${PROJECT_SOURCE_DIR}/cases/moys2001/mill60.toml)
set(TINY --set charge.count=300 --set run.settle_revolutions=0.05
    --set run.record_revolutions=0.05)
# the validated limit of the input: exit 2 naming the key and the range
add_test(NAME stress.cli.dt_past_limit_refused
         COMMAND ${EXPECT} 2 "scene\\.dt_fraction.*\\(0, 0\\.5\\]" -- $<TARGET_FILE:millwear> run
                 ${MOYS} ${TINY} --set scene.dt_fraction=0.8 -o ${CMAKE_CURRENT_BINARY_DIR}/never.h5)
# forced past it: exit 1, the message names the checkpoint, the dump and a smaller dt_fraction
add_test(NAME stress.cli.blowup_exit_1
         COMMAND ${EXPECT} 1 "run stopped: unstable at step .*last good checkpoint: .*cli_blowup\\.ckpt\\.h5.*cli_blowup\\.failed\\.h5.*scene\\.dt_fraction = 0\\.5 \\(now 1\\)"
                 -- $<TARGET_FILE:millwear> run ${MOYS} ${TINY} --force-dt-fraction 1 -q
                 --set output.checkpoint_every=20 -o ${CMAKE_CURRENT_BINARY_DIR}/cli_blowup.h5)
set_tests_properties(stress.cli.dt_past_limit_refused stress.cli.blowup_exit_1
                     PROPERTIES LABELS "stress;cli" TIMEOUT 120)

# kill -9 of a whole `millwear run` during a checkpoint write, during the final result write and
# at random moments: the previous result and checkpoint stay readable and --resume from the
# surviving checkpoint ends bit for bit on the uninterrupted run (with its whole trajectory)
add_test(NAME stress.kill_run
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/kill_run.py $<TARGET_FILE:millwear>
                 ${MOYS} ${CMAKE_CURRENT_BINARY_DIR}/kill_run)
set_tests_properties(stress.kill_run PROPERTIES LABELS "stress;cli;crash" TIMEOUT 300)

# a wear step whose profile update does not converge (TAO allowed no iteration): exit 1 with the
# result so far, the checkpoint at the start of the step and OUT.failed.h5; --resume with the
# solver's iterations back ends bit for bit on the uninterrupted run
add_test(NAME stress.wear_failure
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/wear_failure.py
                 $<TARGET_FILE:millwear> ${MOYS} ${CMAKE_CURRENT_BINARY_DIR}/wear_failure)
set_tests_properties(stress.wear_failure PROPERTIES LABELS "stress;cli;wear" TIMEOUT 300)
