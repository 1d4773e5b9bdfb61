#!/usr/bin/python3
"""Tests of what a user reads from a run: the end-of-run summary (and the warnings of `run -q`),
/provenance (with the chain of checkpoints of a resumed run), `millwear report`, `millwear export`,
the exit status of the result commands on bad input, and the h5py example of docs/output.md (run
as written).

usage: test_result_tools.py MILLWEAR MPIEXEC SOURCE_DIR SHORT_RUNS_DIR WORK_DIR
  SHORT_RUNS_DIR holds matimba.h5 (a wear run) and moys60.h5 (no wear) of the ctest fixture
  output_short_runs.
"""
import base64
import csv
import html.parser
import os
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthetic_3d  # noqa: E402

errors = []


def check(cond, msg):
    if not cond:
        errors.append(msg)
    return cond


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


class Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        for k in ("src", "href"):
            if k in a and tag != "img":
                self.links.append(a[k])

    def handle_data(self, data):
        self.text.append(data)


def test_report(mw, runs, work):
    out = os.path.join(work, "report")
    r = run([mw, "report", os.path.join(runs, "matimba.h5"), "-o", out])
    if not check(r.returncode == 0, f"report: exit {r.returncode}: {r.stderr}"):
        return
    page = Page()
    with open(os.path.join(out, "report.html"), encoding="utf-8") as fh:
        page.feed(fh.read())
    text = " ".join(page.text)
    # every picture `millwear plot` draws of a mill with wear steps (balls.png: /balls)
    pictures = ["pdp.png", "lifter_forces.png", "cell_energy.png", "spectra.png", "profiles.png",
                "timeseries.png", "balls.png"]
    check(len(page.imgs) == len(pictures), f"report: {len(page.imgs)} images, want {len(pictures)}")
    for src in page.imgs:
        if not check(src.startswith("data:image/png;base64,"), f"report: image not embedded: {src[:60]}"):
            continue
        png = base64.b64decode(src.split(",", 1)[1])
        check(png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000, "report: an embedded image is not a PNG")
    check(not page.links, f"report: links to other files: {page.links}")
    for want in ("Matimba", "power (DEM", "Morrell", "toe", "energy balance", "Wear steps",
                 "git commit", "command line", "[[charge.sizes]]", "record_revolutions = 0.02",
                 "shorter than one revolution", "quadrature remainder", "balance residual"):
        check(want in text, f"report: no '{want}' in the page")
    # every term of the energy books is in the file: none is shown as missing
    books = text[text.find("drive work"):text.find("stored in springs")]
    check("—" not in books, f"report: an energy term is missing: {books!r}")


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_export(mw, runs, work):
    h5 = os.path.join(runs, "matimba.h5")
    with h5py.File(h5, "r") as f:
        n, m = f["/cells/impact_energy"].shape
        n_lifters = f["/lifters/force_normal"].shape[0]
        steps = int(f["/wear"].attrs["steps"])
        power = float(f["/summary"].attrs["power_W"])
        e_imp = np.asarray(f["/cells/impact_energy"])
        fn_mean = np.asarray(f["/lifters/force_normal_mean"])
    for what in ("lifters", "cells", "profiles", "summary", "wear"):
        out = os.path.join(work, f"{what}.csv")
        r = run([mw, "export", h5, "--what", what, "-o", out])
        if not check(r.returncode == 0, f"export {what}: exit {r.returncode}: {r.stderr}"):
            continue
        header, rows = read_csv(out)
        if what == "lifters":
            check(len(rows) == 360, f"export lifters: {len(rows)} rows")
            check(len(header) == 8 + 2 * n_lifters, f"export lifters: {len(header)} columns")
            k = header.index("force_normal_mean_N")
            got = np.array([float(r[k]) for r in rows])
            check(np.allclose(got, fn_mean, equal_nan=True), "export lifters: means differ from the file")
        elif what == "cells":
            top = [r for r in rows if r[0] == "top"]
            check(len(top) == n * m, f"export cells: {len(top)} top cells for {n * m}")
            k = header.index("impact_energy_J")
            check(np.allclose([float(r[k]) for r in top], e_imp.ravel()), "export cells: energies differ")
            check("impact_energy_J_m2" in header, "export cells: no energy per m^2")
        elif what == "profiles":
            check(len(rows) == (n + 1) * (m + 1), f"export profiles: {len(rows)} rows")
            check(sum(h.startswith("height_step_") for h in header) == steps + 1,
                  f"export profiles: columns {header}")
        elif what == "summary":
            vals = {(r[0], r[1]): r[2] for r in rows}
            check(abs(float(vals[("/summary", "power_W")]) - power) <= 1e-9 * abs(power),
                  "export summary: power_W differs")
            check(("/provenance", "git_commit") in vals, "export summary: no provenance")
        elif what == "wear":
            check(len(rows) == steps, f"export wear: {len(rows)} rows for {steps} steps")
            check("power_W" in header and "removed_volume_m3" in header, f"export wear: {header}")
    # a table the file does not hold, bad input
    r = run([mw, "export", os.path.join(runs, "moys60.h5"), "--what", "wear", "-o",
             os.path.join(work, "none.csv")])
    check(r.returncode == 2 and "no wear steps" in r.stderr, f"export wear of a run without wear: {r.returncode} {r.stderr}")
    r = run([mw, "export", h5, "--what", "everything", "-o", os.path.join(work, "x.csv")])
    check(r.returncode == 2, f"export --what everything: exit {r.returncode}")


def test_axial(mw, work):
    """`millwear export --what axial` on a synthetic 3D wear result: one row per step and axial
    cell whose cross-section loss equals a recomputation from /wear/step_NNN/height (and s) to
    1e-12 relative, the energies the step's means; a slice is bad input (status 2). `millwear
    plot --slice` draws the 3D figures."""
    r3 = synthetic_3d.write(os.path.join(work, "axial3d.h5"), m=5, length=1.0, seed=21)
    sl = synthetic_3d.write(os.path.join(work, "axial_slice.h5"), m=1, length=0.05, seed=22)
    out = os.path.join(work, "axial.csv")
    r = run([mw, "export", r3, "--what", "axial", "-o", out])
    if not check(r.returncode == 0, f"export axial: exit {r.returncode}: {r.stderr}"):
        return
    header, table = read_csv(out)
    rows = [dict(zip(header, r)) for r in table]
    with h5py.File(r3, "r") as f:
        z = f["/cells/z_nodes"][()]
        h = [f[f"/wear/step_{k:03d}/height"][()] for k in range(synthetic_3d.STEPS + 1)]
        x = [f[f"/wear/step_{k:03d}/s"][()] for k in range(synthetic_3d.STEPS + 1)]
        e = [f[f"/wear/step_{k:03d}/impact_energy"][()] for k in range(synthetic_3d.STEPS)]
    m = len(z) - 1
    check(len(rows) == synthetic_3d.STEPS * m, f"export axial: {len(rows)} rows, want "
          f"{synthetic_3d.STEPS * m}")

    def section(k, j):  # the cell's cross-section: the mean of its two columns' trapezoid areas
        trapz = getattr(np, "trapezoid", None) or np.trapz
        return 0.5 * sum(trapz(h[k][:, c], x[k][:, c]) for c in (j, j + 1))

    def close(a, b):
        return abs(a - b) <= 1e-12 * max(abs(a), abs(b), 1e-300)

    bad = []
    for row in rows:
        k, j = int(row["step"]), int(row["j"])
        a0, ak = section(0, j), section(k, j)
        want = {"z_from_m": z[j], "z_to_m": z[j + 1], "section_area_m2": ak,
                "section_loss_m2": a0 - ak, "section_loss_fraction": 1 - ak / a0,
                "mean_height_loss_m": float(np.mean(h[0][:, j:j + 2] - h[k][:, j:j + 2])),
                "impact_energy_mean_J": float(np.mean(e[k - 1][:, j]))}
        for col, v in want.items():
            if not close(float(row[col]), v):
                bad.append(f"step {k} cell {j} {col}: {row[col]} != {v!r}")
    check(not bad, "export axial: " + "; ".join(bad[:5]))
    # the end cells wear more than the middle in this file: the table shows it
    last = [r for r in rows if int(r["step"]) == synthetic_3d.STEPS]
    frac = [float(r["section_loss_fraction"]) for r in last]
    check(frac[0] > frac[m // 2] and frac[-1] > frac[m // 2],
          f"export axial: end cells do not wear more than the middle: {frac}")
    r = run([mw, "export", sl, "--what", "axial", "-o", os.path.join(work, "axial_slice.csv")])
    check(r.returncode == 2 and "not a 3D wear result" in r.stderr,
          f"export axial of a slice: exit {r.returncode}, {r.stderr!r}")
    figs = os.path.join(work, "axial_figures")
    r = run([mw, "plot", r3, figs, "--slice", sl])
    if check(r.returncode == 0, f"plot --slice: exit {r.returncode}: {r.stderr}"):
        for name in ("axial_loss_map.png", "axial_section_loss.png", "axial_energy.png",
                     "axial_middle_profile.png", "axial_end_effects.png"):
            p = os.path.join(figs, name)
            check(os.path.isfile(p) and os.path.getsize(p) > 1000, f"plot --slice: no {name}")


def test_bad_input(mw, work):
    bad = os.path.join(work, "not_hdf5.h5")
    with open(bad, "w") as fh:
        fh.write("a text file\n")
    for sub in (["plot", bad, os.path.join(work, "p")], ["report", bad, "-o", os.path.join(work, "r")],
                ["export", bad, "--what", "summary", "-o", os.path.join(work, "s.csv")]):
        r = run([mw] + sub)
        check(r.returncode == 2 and "not an HDF5 file" in r.stderr,
              f"{sub[0]} of a non-HDF5 file: exit {r.returncode}, {r.stderr!r}")
        r = run([mw, sub[0], os.path.join(work, "missing.h5")] + sub[2:])
        check(r.returncode == 2 and "not found" in r.stderr,
              f"{sub[0]} of a missing file: exit {r.returncode}, {r.stderr!r}")
    # a Python the user names that cannot run the tool
    good = os.path.join(os.environ.get("SHORT_RUNS", ""), "moys60.h5")
    r = run([mw, "plot", good, os.path.join(work, "p"), "--python", "/bin/false"])
    check(r.returncode == 2 and "--python" in r.stderr, f"plot --python /bin/false: {r.returncode} {r.stderr!r}")
    env = dict(os.environ, MILLWEAR_PYTHON="/no/such/python")
    r = run([mw, "plot", good, os.path.join(work, "p")], env=env)
    check(r.returncode == 2 and "MILLWEAR_PYTHON" in r.stderr, f"MILLWEAR_PYTHON: {r.returncode} {r.stderr!r}")


def test_provenance_and_resume(mw, mpiexec, src, work):
    case = os.path.join(src, "cases", "moys2001", "mill60.toml")
    out = os.path.join(work, "resumed.h5")
    ckpt = os.path.join(work, "resumed.ckpt.h5")
    sets = ["--set", "charge.count=300", "--set", "run.settle_revolutions=0.01",
            "--set", "run.record_revolutions=0.02"]
    mpi = [mpiexec, "-n", "2", "--oversubscribe", "--allow-run-as-root"]
    r = run(mpi + [mw, "run", case, "-o", out, "--stop-after", "1000", "-q"] + sets)
    if not check(r.returncode == 0 and os.path.exists(ckpt), f"stop-after: {r.returncode} {r.stderr}"):
        return
    r = run(mpi + [mw, "run", case, "-o", out, "--resume", ckpt, "--stop-after", "1000", "-q"] + sets)
    check(r.returncode == 0, f"second stop: {r.returncode} {r.stderr}")
    r = run(mpi + [mw, "run", case, "-o", out, "--resume", ckpt] + sets)
    if not check(r.returncode == 0 and os.path.exists(out), f"resume: {r.returncode} {r.stderr}"):
        return
    # the end-of-run summary
    for want in ("power", "kW", "Morrell", "toe, shoulder", "energy balance", "warnings",
                 "shorter than one revolution", "impact + abrasion", "quadrature remainder"):
        check(want in r.stdout, f"end-of-run summary lacks '{want}': {r.stdout!r}")
    balance = [l for l in r.stdout.splitlines() if "energy balance" in l]
    check(len(balance) == 1 and "nan" not in balance[0], f"end-of-run energy balance: {balance!r}")
    with h5py.File(out, "r") as f:
        p = f["/provenance"].attrs
        t = lambda k: p[k].decode() if isinstance(p[k], bytes) else str(p[k])
        chain = t("resumed_from").split("\n")
        check(len(chain) == 2 and all(c.startswith(ckpt) for c in chain),
              f"resume chain: {chain!r}")
        check("step 1000" in chain[0] and "step 2000" in chain[1], f"resume chain steps: {chain!r}")
        check(int(p["ranks"]) == 2 and "2 ranks" in t("hosts"), f"ranks {p['ranks']}, hosts {t('hosts')}")
        check(t("overrides").split("\n") == [s for s in sets if s != "--set"],
              f"overrides {t('overrides')!r}")
        check("--resume" in t("command_line") and case in t("command_line"), f"command line {t('command_line')!r}")
        check(re.fullmatch(r"([0-9a-f]{40}(-dirty)?|unknown)", t("git_commit")) is not None,
              f"git commit {t('git_commit')!r}")
        check(re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", t("started_utc")) is not None,
              f"started {t('started_utc')!r}")
        with open(case) as fh:
            check(f["/provenance/case_text"][()].decode() == fh.read(), "case_text is not the file")
        resolved = f["/provenance/case_resolved"][()].decode()
        for want in ("record_revolutions = 0.02\n", "count = 300\n", "skin = 0.8\n",
                     "[output.spectra]\nenabled = true\n"):
            check(want in resolved, f"case_resolved lacks {want!r}")
        rec = float(f["/summary"].attrs["record_revolutions"])
        check(abs(rec - 0.02) < 1e-4, f"/summary record_revolutions {rec}, not the 0.02 it ran")


def test_quiet_run_warns(mw, src, work):
    """`run -q` prints no summary but still says the result's warnings, on stderr."""
    case = os.path.join(src, "cases", "moys2001", "mill60.toml")
    out = os.path.join(work, "quiet.h5")
    r = run([mw, "run", case, "-o", out, "-q", "--set", "charge.count=300",
             "--set", "run.settle_revolutions=0.01", "--set", "run.record_revolutions=0.02"])
    if not check(r.returncode == 0 and os.path.exists(out), f"run -q: {r.returncode} {r.stderr}"):
        return
    check(r.stdout == "", f"run -q printed on stdout: {r.stdout!r}")
    with h5py.File(out, "r") as f:
        w = f["/summary"].attrs["warnings"]
        w = w.decode() if isinstance(w, bytes) else str(w)
    check("shorter than one revolution" in w, f"a 0.02 rev record has no warning: {w!r}")
    for line in w.split("\n"):
        check(f"[millwear] warning: {line}\n" in r.stderr, f"run -q does not say {line!r}: {r.stderr!r}")


def test_docs_example(src, runs, work):
    """The h5py example of docs/output.md, run as written on a real result."""
    with open(os.path.join(src, "docs", "output.md"), encoding="utf-8") as fh:
        doc = fh.read()
    m = re.search(r"<!-- h5py example: tested -->\s*```python\n(.*?)```", doc, re.S)
    if not check(m is not None, "docs/output.md: no tested h5py example"):
        return
    code = m.group(1)
    check("out/demo.h5" in code, "docs example does not read out/demo.h5")
    d = os.path.join(work, "docs_example")
    os.makedirs(os.path.join(d, "out"), exist_ok=True)
    shutil.copy(os.path.join(runs, "moys60.h5"), os.path.join(d, "out", "demo.h5"))
    r = run([sys.executable, "-c", code], cwd=d)
    check(r.returncode == 0, f"docs example failed: {r.stderr}")
    for want in ("power", "toe", "W", "lifter"):
        check(want in r.stdout, f"docs example prints no '{want}': {r.stdout!r}")


def main():
    mw, mpiexec, src, runs, work = sys.argv[1:6]
    os.environ["SHORT_RUNS"] = runs
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    test_report(mw, runs, work)
    test_export(mw, runs, work)
    test_bad_input(mw, work)
    test_axial(mw, work)
    test_provenance_and_resume(mw, mpiexec, src, work)
    test_quiet_run_warns(mw, src, work)
    test_docs_example(src, runs, work)
    for e in errors:
        print("test_result_tools: FAIL:", e)
    if not errors:
        print("test_result_tools: OK")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
