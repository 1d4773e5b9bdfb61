#!/usr/bin/python3
"""Writes mesh/kendal/unworn.csv, the assumed unworn Kendal lifter, from the Lethabo lifter.

The Kendal profile table is not given (docs/validation.md §3). What is known: the unworn lifter is
110 mm high at most, with a 50 mm high leading face, and it is a double wave like Lethabo's; both
mills have 30 lifters. The Lethabo profile (mesh/lethabo/unworn.csv, thesis Table I.1, heights
from the valley reference line) is mapped node by node:

    s_K = s_L * D_K / D_L                 (the lifter keeps its share of the pitch pi D / 30)
    h_K = 50 mm + (h_L - 10 mm) * (110 mm - 50 mm) / (51.5 mm - 10 mm)

so Lethabo's 10 mm leading (and trailing) face becomes 50 mm, its 51.5 mm peaks become 110 mm, and
its valley (h_L = 0) lies at 35.54 mm; the shape between is Lethabo's, stretched. Run:
    /usr/bin/python3 mesh/kendal/derive_unworn.py
"""
import csv
import os

HERE = os.path.dirname(os.path.abspath(__file__))
D_LETHABO, D_KENDAL = 4.267, 4.692  # m, Table 7.1 (docs/validation.md §3)
FACE_L, PEAK_L = 10.0, 51.5  # mm, Lethabo leading face and peak (Table I.1)
FACE_K, PEAK_K = 50.0, 110.0  # mm, Kendal leading face and maximum height (docs/validation.md §3)


def main():
    rows = []
    with open(os.path.join(HERE, "..", "lethabo", "unworn.csv")) as f:
        lines = [l for l in f if l.strip() and not l.lstrip().startswith("#")]
    reader = csv.reader(lines)
    assert next(reader) == ["s_cm", "h_cm"]
    for s_cm, h_cm in reader:
        s_l, h_l = 10.0 * float(s_cm), 10.0 * float(h_cm)  # mm
        rows.append((s_l * D_KENDAL / D_LETHABO,
                     FACE_K + (h_l - FACE_L) * (PEAK_K - FACE_K) / (PEAK_L - FACE_L)))
    assert abs(rows[0][1] - FACE_K) < 1e-9 and abs(max(h for _, h in rows) - PEAK_K) < 1e-9
    with open(os.path.join(HERE, "unworn.csv"), "w") as f:
        f.write("# Kendal lifter, unworn: ASSUMED profile (the table is not given), derived from\n")
        f.write("# mesh/lethabo/unworn.csv by mesh/kendal/derive_unworn.py (see README.md):\n")
        f.write("# s = s_Lethabo * 4692/4267, h = 50 mm + (h_Lethabo - 10 mm) * 60/41.5\n")
        f.write("s_mm,h_mm\n")
        for s, h in rows:
            f.write(f"{s:.4f},{h:.4f}\n")


if __name__ == "__main__":
    main()
