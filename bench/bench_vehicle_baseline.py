"""The default vehicle-track study against the baseline a researcher would write first.

Goal (issue 8): the default vehicle-track study (``examples/vehicle-track-degraded.json``,
1.2 m at 140 km/h, with the track's modal reduction already in the disk cache)
takes no longer than a plain-scipy implicit simulation of the same passage.

The baseline (:data:`BASELINE`, written here from textbook methods, no railcorr
solver code): the 2D vertical track of the paper in its simplest credible form,

* the 20.54 m 54E1 rail as Timoshenko beam elements every 10 mm (w, theta
  per node; EN 13674-1 nominal A and I, shear coefficient 0.4; the
  interdependent-interpolation element stiffness of Przemieniecki / Friedman
  & Kosmatka with Phi = 12 EI / (kappa G A L^2); lumped translational and
  rotary mass);
* at each of the 35 sleepers one pad spring-damper (1.3 GN/m, 45 kN s/m) to
  a 150 kg sleeper mass on a ballast spring-damper (100 MN/m, 55 kN s/m);
* the wheel (mass, primary suspension, sprung mass) on the rail through a
  Hertz spring N = C_H delta^1.5 (C_H of the same wheel and rail), moving
  at V, the rail displacement read at the wheel by linear interpolation;
* vertical only (no creep force, no wear), start from the static solution;
* implicit Newmark (average acceleration, beta = 1/4, gamma = 1/2) with the
  effective matrix factorised once (scipy.sparse.linalg.splu); per step two
  solves (the free response and the response to the unit contact load) and
  a scalar Newton on the Hertz force;
* time step 10 us (the implicit scheme is unconditionally stable; 50 steps
  per period at the top of the band, 2 kHz) over the same distance as the
  study's run (its default run_length_m, 2.4 m).

The vehicle-track study does much more in the same run (3D beam rail with
torsion and the paper's fastening, non-steady tangential contact, wear,
spectra); the ratio is the study's wall time over the baseline's, both timed
in child processes of this run after an untimed warm-up (numba's cache and
the modal-reduction cache filled).

Writes ``bench/results/vehicle_baseline.json``.
Usage: ``python bench/bench_vehicle_baseline.py`` (or ``./dev bench vehicle_baseline``).
"""

from __future__ import annotations

import os
import tempfile

from _common import Report, ratio, run_child, run_study_example

EXAMPLE = "vehicle-track-degraded.json"

BASELINE = r"""
import json, time
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from railcorr.contact.hertz import RAIL_54E1_CROWN_RADIUS_M, wheel_rail_hertz
from railcorr.models.vehicle import vehicle_parameters
from railcorr.schema import parse_study
study = parse_study(json.load(open(EXAMPLE)))
veh = vehicle_parameters(study.vehicle, study.traction_coefficient)
hertz = wheel_rail_hertz(study.vehicle.wheel_radius_m, RAIL_54E1_CROWN_RADIUS_M, 210e9, 0.3)
t_start = time.perf_counter()
E, nu, rho = 210e9, 0.3, 7850.0
G = E / (2 * (1 + nu))
A, I, kappa = 69.77e-4, 2337.9e-8, 0.4          # EN 13674-1 nominal 54E1; shear coefficient
spans, s, over = 34, 0.6, 0.07
length = spans * s + 2 * over
le = 0.01
ne = int(round(length / le)); le = length / ne
nn = ne + 1
sleepers = over + s * np.arange(spans + 1)
ns = sleepers.size
n = 2 * nn + ns + 2                              # rail (w, theta), sleepers, wheel, sprung mass
iw, isp = 2 * nn + ns, 2 * nn + ns + 1
phi = 12 * E * I / (kappa * G * A * le**2)
c = E * I / ((1 + phi) * le**3)
ke = c * np.array([[12, 6 * le, -12, 6 * le],
                   [6 * le, (4 + phi) * le**2, -6 * le, (2 - phi) * le**2],
                   [-12, -6 * le, 12, -6 * le],
                   [6 * le, (2 - phi) * le**2, -6 * le, (4 + phi) * le**2]])
rows, cols, vals = [], [], []
for e in range(ne):
    d = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
    for a in range(4):
        for b in range(4):
            rows.append(d[a]); cols.append(d[b]); vals.append(ke[a, b])
mass = np.zeros(n)
mass[0:2 * nn:2] = rho * A * le
mass[0:2 * nn:2][[0, -1]] *= 0.5
mass[1:2 * nn:2] = rho * I * le
mass[1:2 * nn:2][[0, -1]] *= 0.5
mass[2 * nn:2 * nn + ns] = 150.0
mass[iw] = veh.wheel_mass_kg
mass[isp] = veh.sprung_mass_kg
crow, ccol, cval = [], [], []
def spring(i, j, k, cc):
    # spring-damper between dofs i and j (j = -1: ground)
    for (p, q, sgn) in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
        if p >= 0 and q >= 0:
            rows.append(p); cols.append(q); vals.append(sgn * k)
            crow.append(p); ccol.append(q); cval.append(sgn * cc)
nodes = np.rint(sleepers / le).astype(int)
for k, node in enumerate(nodes):
    spring(2 * node, 2 * nn + k, 1.3e9, 4.5e4)
    spring(2 * nn + k, -1, 1.0e8, 5.5e4)
spring(iw, isp, veh.primary_stiffness_n_per_m, veh.primary_damping_ns_per_m)
K = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
C = sp.csc_matrix((cval, (crow, ccol)), shape=(n, n))
M = sp.diags(mass).tocsc()
V = study.speed_m_per_s
x0 = over + 17 * s + 0.3                         # a mid-span near the middle of the rail
dt = 1.0e-5
steps = int(np.ceil(study.run_length_m / (V * dt)))
g = veh.gravity_m_per_s2
def contact_vector(x):
    i = min(int(x / le), ne - 1); t = x / le - i
    b = np.zeros(n); b[2 * i] = -(1 - t); b[2 * i + 2] = -t
    return b, i, t
def rail_w(u, i, t):
    return (1 - t) * u[2 * i] + t * u[2 * i + 2]
# static equilibrium under gravity of the vehicle (track weightless, as the study)
load = veh.static_wheel_load_n
b0, i0, t0 = contact_vector(x0)
Ks = K.tolil(); Ks[iw, iw] += 1.0e12; Ks = Ks.tocsc()    # hold the wheel for the static solve
f = b0 * load
f[isp] = -veh.sprung_mass_kg * g
u = splu(Ks).solve(f)
u[iw] = rail_w(u, i0, t0) - hertz.approach_m(load)
u[isp] = u[iw] - veh.sprung_mass_kg * g / veh.primary_stiffness_n_per_m
v = np.zeros(n)
fg = np.zeros(n); fg[iw] = -veh.wheel_mass_kg * g; fg[isp] = -veh.sprung_mass_kg * g
acc = np.zeros(n)
a0, a1 = 4 / dt**2, 2 / dt
lu = splu((K + a0 * M + a1 * C).tocsc())
ch = hertz.c_hertz_n_per_m15
normal = np.zeros(steps)
nf = load
for step in range(steps):
    x = x0 + V * dt * (step + 1)
    b, i, t = contact_vector(x)
    b[iw] = 1.0
    rhs = fg + M @ (a0 * u + 4 / dt * v + acc) + C @ (a1 * u + v)
    u_free = lu.solve(rhs)
    u_unit = lu.solve(b)
    d0 = rail_w(u_free, i, t) - u_free[iw]
    d1 = rail_w(u_unit, i, t) - u_unit[iw]        # < 0: a larger force opens the contact
    for _ in range(30):                           # scalar Newton on N = C_H max(d0 + d1 N, 0)^1.5
        dd = d0 + d1 * nf
        if dd <= 0:
            nf = 0.0 if d0 <= 0 else 0.5 * nf
            if d0 <= 0:
                break
            continue
        r = nf - ch * dd**1.5
        step_n = r / (1 - 1.5 * ch * dd**0.5 * d1)
        nf -= step_n
        if abs(step_n) < 1e-9 * (1 + nf):
            break
    u_new = u_free + nf * u_unit
    acc_new = a0 * (u_new - u) - 4 / dt * v - acc
    v = v + 0.5 * dt * (acc + acc_new)
    u, acc = u_new, acc_new
    normal[step] = nf
wall = time.perf_counter() - t_start
print(json.dumps({"wall_time_s": round(wall, 3), "steps": steps, "time_step_s": dt, "dofs": n,
                  "distance_m": study.run_length_m, "mean_normal_force_n": float(normal[steps // 10:].mean()),
                  "static_load_n": load}))
"""


def main() -> int:
    report = Report("vehicle_baseline",
                    "default vehicle-track study (warm modal-reduction cache) no slower than a plain-scipy "
                    "implicit Newmark 2D beam track with Hertz contact over the same run length")
    cache = tempfile.mkdtemp(prefix="railcorr-bench-cache-")
    os.environ["RAILCORR_CACHE_DIR"] = cache  # the children inherit it (never the user's cache)
    report.data["cache_dir"] = "a temporary folder of this run"
    warm = run_study_example(EXAMPLE)  # untimed: numba kernels and the reduction cache
    report.data["cold_study"] = warm
    study = run_study_example(EXAMPLE, '{"from_cache": result.summary["method"]["reduction_from_cache"], '
                                       '"time_step_s": study.time_step_s, "steps": result.summary["steps"]}')
    example = str((__import__("pathlib").Path(__file__).resolve().parent.parent / "examples" / EXAMPLE))
    base = run_child(BASELINE.replace("EXAMPLE", repr(example)))
    report.data["study"] = study
    report.data["baseline"] = base
    failed = "error" in study or "error" in base
    if not failed:
        r = ratio(study["study_wall_time_s"], base["wall_time_s"])
        report.data["study_over_baseline"] = r
        report.data["goal_met"] = bool(r is not None and r <= 1.0)
        report.data["normalised_study_time"] = report.normalised(study["study_wall_time_s"])
        report.data["normalised_baseline_time"] = report.normalised(base["wall_time_s"])
        print(f"study {study['study_wall_time_s']} s, baseline {base['wall_time_s']} s, ratio {r}", flush=True)
    else:
        report.data["goal_met"] = False
    report.write()
    return 0 if report.data["goal_met"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
