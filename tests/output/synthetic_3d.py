"""Synthetic wear results written with h5py for the tests of the 3D figures and the axial table
(test_plot.py, test_result_tools.py): a 3D result of 5 axial cells whose end cells wear more, and
a one-slice result of the same profile. Written as millwear writes them: /wear/step_NNN/height
[n+1, m+1] and s before each step and after the last, /wear/step_NNN/impact_energy and
abrasion_energy [n, m] of the steps, /cells/s_nodes and /cells/z_nodes; with `hours` (one value
per step) a run in real time: the steps' hours and service_hours attributes and /summary
start_service_hours = 0."""
import h5py
import numpy as np

N_S = 12  # wear cells along s
STEPS = 3


def dset(f, path, data, units):
    d = f.create_dataset(path, data=data)
    d.attrs["units"] = np.bytes_(units)
    return d


def write(path, m, length, seed, hours=None):
    """A wear result with m axial cells over `length` metres and STEPS wear steps; `hours`: the
    real operating hours of each step (None: a calibrated run, NaN hours)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 0.24, N_S + 1)
    z = np.linspace(0.0, length, m + 1)
    h0 = 0.02 + 0.02 * np.sin(np.pi * s / 0.12) ** 2
    zc = (z - 0.5 * length) / (0.5 * length) if m > 1 else np.zeros(m + 1)
    with h5py.File(path, "w") as f:
        dset(f, "/cells/s_nodes", s, "m")
        dset(f, "/cells/z_nodes", z, "m")
        h = np.repeat(h0[:, None], m + 1, axis=1)
        f.create_group("/summary").attrs["start_service_hours"] = 0.0
        age = 0.0
        for k in range(STEPS + 1):
            g = f"/wear/step_{k:03d}"
            dset(f, g + "/height", h, "m")
            # the nodes' s moves a little with the wear (as the normal discretisation moves it)
            dset(f, g + "/s", s[:, None] + 1e-4 * k * np.sin(7 * s)[:, None] + 0 * z[None, :], "m")
            if k == STEPS:
                break
            e = rng.uniform(0.5, 1.5, (N_S, m)) * (1 + 2 * np.exp(-((0.5 * (s[1:] + s[:-1]) - 0.06) / 0.03) ** 2))[:, None]
            dset(f, g + "/impact_energy", e, "J")
            dset(f, g + "/abrasion_energy", 0.3 * e[::-1], "J")
            f[g].attrs["power_W"] = 100.0 + k
            step_hours = float(hours[k]) if hours is not None else float("nan")
            age += step_hours
            f[g].attrs["hours"] = step_hours
            f[g].attrs["service_hours"] = age
            # the next profile: a wave of loss along s, larger towards the end walls
            loss = 1e-3 * (1 + 0.5 * zc ** 2)[None, :] * (1 + np.sin(np.pi * s / 0.12) ** 2)[:, None]
            h = h - loss * rng.uniform(0.8, 1.2, loss.shape)
    return path
