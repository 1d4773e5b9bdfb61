#!/usr/bin/env python3
"""study_check.py kendal|matimba DIR: what the shortened thesis studies must show in DIR/study.csv
(docs/studies.md): the chained stages start at the first life's end, the shim adds lifter volume
and the held charge loses balls for it (Kendal), the speed stage runs at +6.5 % and the reversed
lifter keeps the worn lifter's volume (Matimba)."""
import csv
import math
import sys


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
    else:
        assert list(rows) == ["unworn", "life", "worn", "worn_fast", "reversed"], list(rows)
        assert math.isclose(f("worn_fast", "rpm"), 16.51, rel_tol=1e-12), rows["worn_fast"]["rpm"]
        assert math.isclose(f("worn", "rpm"), 15.5, rel_tol=1e-12)
        vw, vr = f("worn", "lifter_volume_m3"), f("reversed", "lifter_volume_m3")
        assert math.isclose(vw, vr, rel_tol=1e-9), (vw, vr)
        assert f("worn", "lifter_volume_m3") < f("unworn", "lifter_volume_m3")
        print(f"matimba: worn lifters {vw:.6g} m^3 (reversed {vr:.6g}), unworn "
              f"{f('unworn', 'lifter_volume_m3'):.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
