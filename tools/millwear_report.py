#!/usr/bin/env python3
"""millwear report OUT.h5 -o DIR -- a self-contained HTML report of a millwear result.

Writes DIR/report.html: the run's provenance (program, commit, command line, machine, the
checkpoints a resumed run continued), its warnings, the summary tables (power from the DEM and
from Morrell's model, toe and shoulder, energy balance, energies by contact, wear steps), every
picture of `millwear plot` embedded in the page (no file beside it is needed: the page reads
offline and can be mailed alone), and the case echoed twice, as the file was and as the run
resolved it. The pictures are also left in DIR as PNG files.

Exit status: 0 done, 2 bad input (missing or not HDF5).
"""
import argparse
import base64
import html
import math
import os
import re
import sys

try:
    import h5py
except ImportError as e:  # pragma: no cover - environment problem
    print(f"millwear report: {e} (Debian: apt-get install python3-numpy python3-h5py "
          f"python3-matplotlib)", file=sys.stderr)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import millwear_plot  # noqa: E402  (the pictures)
from millwear_plot import attr, text  # noqa: E402

CSS = """
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; vertical-align: top; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
.warn { background: #fff4e0; border-left: 4px solid #e69500; padding: 0.4em 0.8em; }
figure { margin: 1em 0; } img { max-width: 100%; } figcaption { font-size: 0.9em; color: #555; }
"""


def num(v, fmt="{:.4g}", unit=""):
    if isinstance(v, str):
        return html.escape(v)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return html.escape(fmt.format(v) + (f" {unit}" if unit else ""))


def table(rows, header=None):
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        cells = []
        for k, c in enumerate(r):
            cls = ' class="num"' if k > 0 and re.match(r"^[-+0-9.—]", c or "") else ""
            cells.append(f"<td{cls}>{c}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def provenance(f):
    g = "/provenance"
    rows = []
    for key, name in (("millwear_version", "millwear"), ("git_commit", "git commit"),
                      ("started_utc", "started (UTC)"), ("finished_utc", "finished (UTC)"),
                      ("command_line", "command line"), ("working_directory", "folder"),
                      ("ranks", "MPI ranks"), ("hosts", "hosts"), ("case_file", "case file"),
                      ("overrides", "--set overrides"), ("resumed_from", "resumed from")):
        v = attr(f, g, key, "")
        if isinstance(v, float):
            v = f"{v:.0f}"
        if key in ("overrides", "resumed_from") and not v:
            v = "none"
        rows.append([html.escape(name), "<br>".join(html.escape(x) for x in str(v).split("\n"))])
    return table(rows)


def summary(f):
    s = "/summary"
    P = attr(f, s, "power_W")
    Pm = attr(f, s, "power_morrell_W")
    src = attr(f, s, "toe_shoulder_from", "")
    k = attr(f, s, "toe_shoulder_lifters")
    nl = attr(f, s, "n_lifters")
    how = ("pooled curve of all lifters (record shorter than a revolution per lifter)"
           if src == "pooled" else
           f"circular mean of {k:.0f} of {nl:.0f} lifters" if math.isfinite(k) and math.isfinite(nl)
           else "")
    band = lambda name: (f"{attr(f, s, name + '_earliest_deg'):.1f}–{attr(f, s, name + '_latest_deg'):.1f}°"
                         if math.isfinite(attr(f, s, name + "_earliest_deg")) else "—")
    rows = [
        ["power (DEM, drive torque × ω over the record)", num(P / 1e3 if math.isfinite(P) else P, "{:.4g}", "kW")
         + f" ({num(P, '{:.4g}', 'W')})"],
        ["power (Morrell's model, from this run's toe and shoulder)",
         num(Pm / 1e3 if math.isfinite(Pm) else Pm, "{:.4g}", "kW")
         + (f" (Morrell / DEM = {Pm / P:.3f})" if math.isfinite(Pm) and math.isfinite(P) and P else "")],
        ["power from the dissipation rate", num(attr(f, s, "power_from_dissipation_W"), "{:.4g}", "W")],
        ["torque", num(attr(f, s, "torque_Nm"), "{:.4g}", "N m")],
        ["toe", num(attr(f, s, "toe_deg"), "{:.1f}", "°") + f" ({html.escape(how)}; lifters {band('toe')})"],
        ["shoulder", num(attr(f, s, "shoulder_deg"), "{:.1f}", "°") + f" (lifters {band('shoulder')})"],
        ["energy balance error", num(100 * attr(f, s, "energy_balance_error"), "{:.3g}", "%")],
        ["speed", num(attr(f, s, "rpm"), "{:.4g}", "rpm")
         + f" ({num(100 * attr(f, s, 'fraction_critical'), '{:.1f}')} % of critical)"],
        ["balls", num(attr(f, s, "n_particles"), "{:.0f}")],
        ["revolutions to settle / recorded", num(attr(f, s, "settle_revolutions"), "{:.4g}") + " / "
         + num(attr(f, s, "record_revolutions"), "{:.4g}")],
        ["simulated time / recorded", num(attr(f, s, "time_s"), "{:.4g}", "s") + " / "
         + num(attr(f, s, "recorded_time_s"), "{:.4g}", "s")],
        ["time step (critical scale)", num(attr(f, s, "dt_s"), "{:.4g}", "s") + " ("
         + num(attr(f, s, "critical_dt_s"), "{:.4g}", "s") + ")"],
        ["steps", num(attr(f, s, "n_steps"), "{:.0f}")],
        ["wall time of the steps", num(attr(f, s, "wall_seconds"), "{:.4g}", "s")],
        ["charge centre of mass", num(attr(f, "/charge", "centre_of_mass_angle_deg"), "{:.1f}", "°")],
    ]
    return table([[html.escape(a), b] for a, b in rows])


def energies(f):
    if "/energy" not in f:
        return ""
    rows = []
    for k in sorted(f["/energy"]):
        g = f["/energy"][k]
        if not isinstance(g, h5py.Group):
            continue
        rows.append([html.escape(k.replace("_", "–", 1).replace("_", " ")),
                     num(attr(f, g.name, "impact_J"), "{:.4g}"),
                     num(attr(f, g.name, "abrasion_J"), "{:.4g}"),
                     num(attr(f, g.name, "recorded_impact_J"), "{:.4g}"),
                     num(attr(f, g.name, "recorded_abrasion_J"), "{:.4g}")])
    e = "/energy"
    books = [["drive work", num(attr(f, e, "drive_work_J"), "{:.6g}", "J")]]
    for name, key in (("impact", "impact_J"), ("abrasion", "abrasion_J"),
                      ("quadrature remainder", "quadrature_J"),
                      ("balance residual", "balance_residual_J")):
        books.append([name, num(attr(f, e, key), "{:.6g}", "J")])
    for name, key in (("kinetic", "kinetic"), ("potential", "potential"),
                      ("stored in springs", "stored")):
        books.append([f"{name} at the start → end",
                      num(attr(f, e, f"initial_{key}_J"), "{:.6g}", "J") + " → "
                      + num(attr(f, e, f"final_{key}_J"), "{:.6g}", "J")])
    return (table(rows, ["contact", "impact J (run)", "abrasion J (run)", "impact J (record)",
                         "abrasion J (record)"]) + table(books))


def wear(f):
    if "/wear" not in f:
        return ""
    steps = sorted((k for k in f["/wear"] if re.fullmatch(r"step_\d+", k)
                    and isinstance(f["/wear"][k], h5py.Group) and len(f["/wear"][k].attrs)),
                   key=lambda k: int(k[5:]))
    if not steps:
        return ""
    names = []
    for k in steps:
        for a in f["/wear"][k].attrs:
            if not a.endswith("_units") and a not in names:
                names.append(a)
    rows = []
    for k in steps:
        g = f["/wear"][k]
        row = [str(int(k[5:]) + 1)]
        for a in names:
            v = g.attrs.get(a)
            row.append(num(float(v), "{:.4g}") if v is not None and not isinstance(v, bytes)
                       else html.escape(text(v)) if v is not None else "—")
        rows.append(row)
    return table(rows, ["step"] + names)


def figures(f, out_dir):
    paths = millwear_plot.draw_all(f, out_dir)
    captions = {
        "lifter_forces.png": "Forces of the balls on a lifter against its angle, with toe and shoulder.",
        "pdp.png": "Position density of the ball centres over the record.",
        "cell_energy.png": "Impact and abrasion energy per unit area on the lifter surface.",
        "spectra.png": "Impact-energy spectra of the collisions (events outside the bins hatched).",
        "profiles.png": "The lifter profile before each wear step and after the last.",
        "timeseries.png": "Torque, power and kinetic energy against time (settling shaded).",
        "balls.png": "Impact and abrasion energy per ball and per unit ball volume, by size class.",
        "axial_loss_map.png": "Height loss of every wear step over the wear grid, s against z.",
        "axial_section_loss.png": "Cross-section lost per axial cell against z after each step.",
        "axial_energy.png": "Impact energy per cell normalised by its mean, per axial cell and "
                            "for the whole mill.",
        "axial_middle_profile.png": "The worn profile at the middle of the mill after each step.",
        "axial_end_effects.png": "Cross-section lost in the first and last axial cells over the "
                                 "middle's.",
    }
    out = []
    for p in paths:
        with open(p, "rb") as fh:
            data = base64.b64encode(fh.read()).decode("ascii")
        name = os.path.basename(p)
        out.append(f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{data}">'
                   f"<figcaption>{html.escape(name)}: {html.escape(captions.get(name, ''))}"
                   f"</figcaption></figure>")
    return "\n".join(out)


def case_texts(f):
    out = []
    for name, what in (("case_text", "The case file as it was when the run started"),
                       ("case_resolved", "The case as the run resolved it (every default, every "
                                         "override, paths resolved)")):
        p = "/provenance/" + name
        if p in f:
            t = text(f[p][()])
            out.append(f"<h3>{html.escape(what)}</h3><pre>{html.escape(t)}</pre>")
    return "\n".join(out) or "<p>This result file holds no copy of its case.</p>"


def report(f, path, out_dir):
    title = ""
    if "/provenance/case_resolved" in f:
        m = re.search(r'^title = "(.*)"$', text(f["/provenance/case_resolved"][()]), re.M)
        title = m.group(1) if m else ""
    warn = attr(f, "/summary", "warnings", "")
    warn_html = ("".join(f'<p class="warn">{html.escape(w)}</p>' for w in warn.split("\n") if w)
                 if isinstance(warn, str) and warn else "<p>none</p>")
    sections = [
        f"<h1>millwear result: {html.escape(title or os.path.basename(path))}</h1>",
        f"<p>{html.escape(os.path.abspath(path))}</p>",
        "<h2>Warnings</h2>", warn_html,
        "<h2>Summary</h2>", summary(f),
        "<h2>Energies</h2>", energies(f),
    ]
    w = wear(f)
    if w:
        sections += ["<h2>Wear steps</h2>", w]
    sections += ["<h2>Figures</h2>", figures(f, out_dir),
                 "<h2>Provenance</h2>", provenance(f),
                 "<h2>Case</h2>", case_texts(f)]
    body = "\n".join(s for s in sections if s)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>millwear: {html.escape(title or os.path.basename(path))}</title>"
            f"<style>{CSS}</style></head><body>\n{body}\n</body></html>\n")


def main(argv=None):
    p = argparse.ArgumentParser(prog="millwear report",
                                description="Write a self-contained HTML report of a result.")
    p.add_argument("result")
    p.add_argument("out_dir", help="folder for report.html and the PNG files (created)")
    a = p.parse_args(argv)
    f = millwear_plot.open_result(a.result)
    if f is None:
        return 2
    os.makedirs(a.out_dir, exist_ok=True)
    with f:
        page = report(f, a.result, a.out_dir)
    out = os.path.join(a.out_dir, "report.html")
    with open(out + ".tmp", "w", encoding="utf-8") as fh:
        fh.write(page)
    os.replace(out + ".tmp", out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
