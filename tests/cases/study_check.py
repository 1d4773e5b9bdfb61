#!/usr/bin/env python3
"""study_check.py kendal|matimba|pattern DIR: what the shortened thesis studies must show in DIR/study.csv
(docs/studies.md): the chained stages start at the first life's end, the shim adds lifter volume
and the held charge loses balls for it (Kendal), the speed stage runs at +6.5 % and the reversed
lifter keeps the worn lifter's volume (Matimba), half new holds the mean lifter (Lethabo pattern); every stage's numbers carry their spread over
the recording blocks (NAME_sd beside NAME, from the single run's /window or the last wear step's
row) and study.md shows them as mean ± sd."""
import csv
import math
import sys

import h5py

# the numbers of the table against lifter age that study.csv carries with their spread
SPREAD = ("power_W", "toe_deg", "shoulder_deg", "charge_angle_deg", "fit_intercept_m_s",
          "fit_slope_per_s", "ball_ball_impact_J", "ball_ball_abrasion_J", "ball_lifter_impact_J",
          "ball_lifter_abrasion_J")


def check_spreads(d, rows):
    """NAME_sd beside NAME for every stage, equal to the row of its result; mean ± sd in study.md."""
    cols = next(csv.reader(open(f"{d}/study.csv")))
    md = open(f"{d}/study.md").read()
    for name in SPREAD:
        assert cols.index(name + "_sd") == cols.index(name) + 1, (name, cols)
    for stage, r in rows.items():
        with h5py.File(f"{d}/{r['result']}", "r") as f:
            if "window" in f:
                assert "wear" not in f, stage
                grp = "/window"
            else:
                grp = f"/wear/step_{int(f['/wear'].attrs['steps']) - 1:03d}"
            assert r["spread_from"] == grp, (stage, r["spread_from"], grp)
            a = f[grp].attrs
            assert int(r["blocks"]) == int(a["blocks"]) >= 2, (stage, r["blocks"])
            for name in SPREAD:
                v, sd = float(r[name + "_sd"]), float(a[name + "_sd"])
                assert math.isclose(v, sd, rel_tol=1e-9) or (math.isnan(v) and math.isnan(sd)), \
                    (stage, name, v, sd)
            p, psd = float(r["power_W"]), float(r["power_W_sd"])
            assert math.isclose(p, float(f["/summary"].attrs["power_W"]), rel_tol=1e-9), stage
            assert math.isfinite(psd) and psd > 0, (stage, psd)
            assert math.isfinite(float(r["charge_angle_deg_sd"])), stage
            line = f"| {stage} | — | {p:.0f} ± {psd:.0f} |"
            assert line in md, (line, md)
    print(f"spreads: {len(rows)} stages, {len(SPREAD)} numbers with NAME_sd, study.md mean ± sd")


def main():
    which, d = sys.argv[1], sys.argv[2]
    rows = {r["stage"]: r for r in csv.DictReader(open(f"{d}/study.csv"))}
    f = lambda s, k: float(rows[s][k])  # noqa: E731
    steps = list(csv.DictReader(open(f"{d}/steps.csv")))
    assert steps and {"power_W", "service_hours", "max_height_m"} <= set(steps[0]), steps[:1]
    if which == "kendal":
        assert list(rows) == ["unworn", "life", "worn", "shimmed", "shimmed_life"], list(rows)
        end = f("life", "end_service_hours")
        assert end > 0, end
        for s in ("worn", "shimmed", "shimmed_life"):
            assert rows[s]["lifters_from"] == "life:last", rows[s]
            assert math.isclose(f(s, "start_service_hours"), end, rel_tol=1e-12), (s, end)
        dv = f("shimmed", "lifter_volume_m3") - f("worn", "lifter_volume_m3")
        assert dv > 0, f"the shim added no volume: {dv}"
        assert f("shimmed_life", "end_service_hours") > end
        print(f"kendal: shim +{dv:.6g} m^3 of lifter; balls {rows['worn']['n_particles']} -> "
              f"{rows['shimmed']['n_particles']} (count fixed here: charge.count)")
    elif which == "matimba":
        assert list(rows) == ["unworn", "life", "worn", "worn_fast", "reversed"], list(rows)
        assert math.isclose(f("worn_fast", "rpm"), 16.51, rel_tol=1e-12), rows["worn_fast"]["rpm"]
        assert math.isclose(f("worn", "rpm"), 15.5, rel_tol=1e-12)
        vw, vr = f("worn", "lifter_volume_m3"), f("reversed", "lifter_volume_m3")
        assert math.isclose(vw, vr, rel_tol=1e-9), (vw, vr)
        assert f("worn", "lifter_volume_m3") < f("unworn", "lifter_volume_m3")
        print(f"matimba: worn lifters {vw:.6g} m^3 (reversed {vr:.6g}), unworn "
              f"{f('unworn', 'lifter_volume_m3'):.6g}")
    elif which == "pattern":
        assert list(rows) == ["all_new", "life", "worn", "half_new", "half_new_life"], list(rows)
        for s in ("worn", "half_new"):
            assert rows[s]["lifters_from"] == "life:last", rows[s]
        assert rows["half_new_life"]["lifters_from"] == "life:006", rows["half_new_life"]
        vn, vw, vh = (f(s, "lifter_volume_m3") for s in ("all_new", "worn", "half_new"))
        # every second lifter new, the others worn out: the liner's volume is the mean of the two
        assert vw < vh < vn, (vn, vw, vh)
        assert math.isclose(vh, 0.5 * (vn + vw), rel_tol=1e-9), (vn, vw, vh)
        # the half-new life: every second lifter new, the others the life's lifter after its step 6,
        # whose age the run starts at, so its liner holds more than half new with worn-out lifters
        vl = f("half_new_life", "lifter_volume_m3")
        assert vh < vl < vn, (vh, vl, vn)
        with h5py.File(f"{d}/{rows['life']['result']}", "r") as g:
            age6 = float(g["/wear/step_005"].attrs["service_hours"])
        assert math.isclose(f("half_new_life", "start_service_hours"), age6, rel_tol=1e-9), \
            (f("half_new_life", "start_service_hours"), age6)
        print(f"pattern: lifter volume all new {vn:.6g}, half new {vh:.6g}, worn {vw:.6g}, "
              f"half new life {vl:.6g} m^3 from {age6:.1f} h")
    else:
        raise SystemExit(f"study_check.py: unknown study {which!r} (kendal, matimba or pattern)")
    check_spreads(d, rows)  # every stage of either study
    return 0


if __name__ == "__main__":
    sys.exit(main())
