"""The bench rows of the full-length 3D Lethabo wear life (full3d_life.sh runs it; this reads what
it left): one row per wear step in bench/results/lethabo_full3d_life.csv, and the cell-energy noise
against the window in bench/results/full3d_cell_noise.csv.

  /usr/bin/python3 full3d_report.py RESULT.h5 STAMPED.log TIME.txt PREFIX RANKS LIFE_CSV NOISE_CSV \
      [TABLES.md]

TABLES.md (optional): the per-step table and the cross-section loss per axial cell as Markdown,
as cases/lethabo/README.md shows them.

STAMPED.log: the run's stderr, each line led by its UTC time in seconds (full3d_life.sh).
TIME.txt: /usr/bin/time -v of the mpirun. PREFIX: the bench rows' common leading columns.

The split of each wear step's wall time: the DEM window ends at the step's last progress line
plus the steps still to run at the window's rate; the rest, up to the "wear step k/N" line, is
the profile update (TAO solve, the new mesh, the checkpoint and result writes).

The cell-energy noise: each of the 30 lifters sweeps the whole charge once per revolution, so a
lifter's energy per cell over one revolution is one independent sample of the cell's energy, and
the wear update uses the mean over the lifters. The mean over n lifters of a window of R
revolutions is a sample of n R lifter-revolutions: its relative standard error, measured over
random subsets of n of the 30 lifters of the last window (/cells/*_by_lifter), is the noise of a
window of n R / 30 revolutions of the whole mill. Weighted energy a_impact E_impact + a_abrasion
E_abrasion (the wear law's weights), cells of the middle of the mill (the end cells have their
own mean), summarised as the energy-weighted rms over the cells.
"""
import os
import re
import sys

import h5py
import numpy as np


def stamped_lines(path):
    out = []
    for line in open(path, encoding="utf-8", errors="replace"):
        t, _, text = line.partition(" ")
        try:
            out.append((float(t), text.rstrip("\n")))
        except ValueError:
            pass
    return out


PROGRESS = re.compile(r"\[millwear\] (settle|record) rev ([0-9.]+)/([0-9.]+) .* ([0-9.]+) steps/s")
STEP = re.compile(r"\[millwear\] wear step (\d+)/(\d+):")


def split_times(lines, steps_per_rev, per_window_rev, start):
    """[(window_s, update_s)] per wear step from the stamped log; start: the process's start
    (the first window's time includes the set-up)."""
    out = []
    last = None
    for t, text in lines:
        m = PROGRESS.search(text)
        if m:
            last = (t, float(m.group(2)), float(m.group(4)))
            continue
        m = STEP.search(text)
        if m and last is not None:
            k = int(m.group(1))
            end_rev = k * per_window_rev
            left = max(0.0, end_rev - last[1]) * steps_per_rev / max(last[2], 1e-9)
            window_end = min(t, last[0] + left)
            out.append((window_end - start, t - window_end))
            start = t
            last = None
    return out


def rel_noise(w_by_lifter, n, rng, draws=400):
    """Energy-weighted rms over the cells of the relative standard deviation of the mean over n
    random lifters (without replacement) of w_by_lifter [N_L, cells]."""
    nl = w_by_lifter.shape[0]
    means = np.array([w_by_lifter[rng.choice(nl, n, replace=False)].mean(axis=0)
                      for _ in range(draws)])
    mu = w_by_lifter.mean(axis=0)
    ok = mu > 0
    rel = means[:, ok].std(axis=0) / mu[ok]
    if n < nl:  # finite-population correction undone: the 30 lifters are a sample of passes
        rel /= np.sqrt((nl - n) / (nl - 1))
    wgt = mu[ok] / mu[ok].sum()
    return float(np.sqrt((wgt * rel ** 2).sum()))


def main(argv):
    res, stamped, timefile, prefix, ranks, life_csv, noise_csv = argv[:7]
    tables = argv[7] if len(argv) > 7 else None
    f = h5py.File(res, "r")
    summ = f["/summary"].attrs
    balls = int(summ["n_particles"])
    lines = stamped_lines(stamped)
    # steps per revolution: the case's dt and speed
    dt = float(summ["dt_s"])
    omega = float(summ["omega_rad_s"])
    steps_per_rev = 2 * np.pi / omega / dt
    settle = float(summ["settle_revolutions"])
    record = float(summ["record_revolutions"])
    wall = maxrss = None
    for line in open(timefile):
        if "Elapsed (wall clock)" in line:
            v = line.rsplit(" ", 1)[1].strip().split(":")
            wall = sum(float(x) * 60 ** i for i, x in enumerate(reversed(v)))
        if "Maximum resident set size" in line:
            maxrss = int(line.rsplit(" ", 1)[1])
    # the process started `wall` before its last line (a log stamped while it was written)
    times = split_times(lines, steps_per_rev, settle + record, lines[-1][0] - wall)
    steps = sorted((k for k in f["/wear"] if "predicted_volume" in f["/wear"][k]),
                   key=lambda k: int(k[5:]))
    header = ("ranks,balls,settle_rev,record_rev,process_wall_s,max_rank_rss_kb,step,window_wall_s,"
              "update_wall_s,hours,service_hours,power_W,power_W_sd,power_rel,toe_deg,"
              "shoulder_deg,shoulder_deg_sd,sum_V_m3,sum_Vp_m3,ratio,iterations,converged,"
              "volume_lost_fraction,max_height_mm")
    md = ["| step | hours | age at end (h) | volume lost | max height (mm) | power (kW) | toe (°) | "
          "shoulder (°) | ΣV'/ΣV | TAO its | window (s) | update (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = []
    for i, k in enumerate(steps):  # one CSV row and one Markdown row per wear step
        a = {n: float(v) for n, v in f["/wear"][k].attrs.items() if np.ndim(v) == 0
             and np.issubdtype(np.asarray(v).dtype, np.number)}
        V = float(np.sum(f["/wear"][k]["predicted_volume"][()]))
        Vp = float(np.sum(f["/wear"][k]["removed_volume"][()]))
        w, u = times[i] if i < len(times) else (float("nan"), float("nan"))
        rows.append(f"{prefix},{ranks},{balls},{settle:.4g},{record:.4g},{wall:.1f},{maxrss},"
                    f"{i + 1},{w:.1f},{u:.1f},{a['hours']:.2f},{a['service_hours']:.1f},"
                    f"{a['power_W']:.1f},{a['power_W_sd']:.1f},{a['power_rel']:.4f},"
                    f"{a['toe_deg']:.2f},{a['shoulder_deg']:.2f},{a['shoulder_deg_sd']:.2f},"
                    f"{V:.6g},{Vp:.6g},{Vp / V:.6f},{int(a['iterations'])},{int(a['converged'])},"
                    f"{a['volume_lost_fraction']:.6f},{1000 * a['max_height_m']:.2f}")
        md.append(f"| {i + 1} | {a['hours']:,.0f} | {a['service_hours']:,.0f} | "
                  f"{100 * a['volume_lost_fraction']:.2f} % | {1000 * a['max_height_m']:.2f} | "
                  f"{a['power_W'] / 1000:.1f} ± {a['power_W_sd'] / 1000:.1f} | "
                  f"{a['toe_deg']:.1f} | {a['shoulder_deg']:.1f} ± {a['shoulder_deg_sd']:.1f} | "
                  f"{Vp / V:.4f} | {int(a['iterations'])} | {w:.0f} | {u:.1f} |")
    write_rows(life_csv, header, rows)

    # the cell-energy noise against the window, from the last window's lifters, with the Eskom
    # law's weights (a_impact 1, a_abrasion 0.1)
    c = f["/cells"]
    Wl = c["impact_energy_by_lifter"][()] + 0.1 * c["abrasion_energy_by_lifter"][()]
    nl, _, m = Wl.shape
    mid = list(range(2, m - 2)) if m > 4 else list(range(m))
    ends = [0, m - 1] if m > 4 else []
    rng = np.random.default_rng(1)
    header = ("method,lifters,window_rev,rel_noise_middle,rel_noise_end_cells,"
              "rel_noise_from_one_lifter_revolution")
    rows = []
    one = rel_noise(Wl[:, :, mid].reshape(nl, -1), 1, rng)
    for n in (1, 2, 3, 5, 10, 15):
        if n >= nl:
            continue
        rm = rel_noise(Wl[:, :, mid].reshape(nl, -1), n, rng)
        re_ = rel_noise(Wl[:, :, ends].reshape(nl, -1), n, rng) if ends else float("nan")
        rows.append(f"{prefix},lifter subsets,{n},{n * record / nl:.4g},{rm:.4g},{re_:.4g},"
                    f"{one / np.sqrt(n):.4g}")
    # the whole window (all lifters), measured independently: the middle axial cells are
    # replicas of each other, so their scatter about their mean profile is the window's noise
    Wm = Wl.mean(axis=0)[:, mid]
    prof = Wm.mean(axis=1, keepdims=True)
    ok = prof[:, 0] > 0
    J = len(mid)
    wgt = prof[ok, 0] / prof[ok, 0].sum()
    var = ((Wm[ok] - prof[ok]) / prof[ok]) ** 2
    scatter = float(np.sqrt(np.sum(wgt * var.sum(axis=1)) / (J - 1)))
    rows.append(f"{prefix},axial replicas,{nl},{record:.4g},{scatter:.4g},nan,"
                f"{one / np.sqrt(nl):.4g}")
    write_rows(noise_csv, header, rows)
    if tables:
        with open(tables, "w") as o:
            o.write("\n".join(md) + "\n\n")
            o.write(axial_table(f) + "\n")
    print(f"cell noise: one lifter-revolution {one:.3f}; the window ({nl} lifters x {record:g} rev) "
          f"{one / np.sqrt(nl):.4f} from it, {scatter:.4f} measured as the scatter of the {J} "
          f"middle axial cells about their mean profile")


def axial_table(f):
    """The cross-section lost per axial cell (rows) after each wear step (columns), with the whole
    mill, the middle and the end cells over the middle (tools/axial_wear.py's definitions)."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../tools"))
    import axial_wear
    ax = axial_wear.Axial(f)
    n = len(ax.steps) - 1
    frac = [ax.section_loss(k)[1] for k in range(1, n + 1)]
    mid = [ax.middle_loss(k) for k in range(1, n + 1)]
    out = ["| cross-section lost (%) | z (m) | " + " | ".join(f"after {k}" for k in range(1, n + 1)) + " |",
           "|" + "---|" * (n + 2)]
    for j in range(ax.m):
        out.append(f"| cell {j} | {ax.z[j]:.2f}–{ax.z[j + 1]:.2f} | " +
                   " | ".join(f"{100 * frac[k][j]:.2f}" for k in range(n)) + " |")
    out.append("| whole mill | | " + " | ".join(f"{100 * ax.section_loss_whole(k):.2f}"
                                             for k in range(1, n + 1)) + " |")
    out.append("| middle | | " + " | ".join(f"{100 * m:.2f}" for m in mid) + " |")
    out.append("| first / middle | | " + " | ".join(f"{frac[k][0] / mid[k]:.3f}" for k in range(n)) + " |")
    out.append("| last / middle | | " + " | ".join(f"{frac[k][-1] / mid[k]:.3f}" for k in range(n)) + " |")
    return "\n".join(out)


def write_rows(path, header, rows):
    prefix_header = "commit,date_utc,machine,cpu,nproc,loadavg_1m_before,loadavg_1m_after"
    new = not os.path.exists(path) or os.path.getsize(path) == 0
    with open(path, "a") as o:
        if new:
            o.write(prefix_header + "," + header + "\n")
        for r in rows:
            o.write(r + "\n")
    print("\n".join(rows[-3:]))


if __name__ == "__main__":
    main(sys.argv[1:])
