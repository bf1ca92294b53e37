"""What would a compiled control period buy? A measured probe for issue 14's speed target.

    pip install numba          # not a dependency of quad-vtol: this probe only
    python benchmarks/probe_compiled_period.py [--members 160] [--duration 6] [--repeats 3]

docs/performance.md ("What batching can buy") fits the batch loop's cost per member-period
as ~13.2 us that every member pays plus ~630 us of Python per period shared by the batch,
against a rollout floor of ~8-9 us: no batch size takes today's loop under ~1.6x the floor,
and the benchmark suite's 1.5x needs the period's per-member work compiled. This probe
measures that instead of estimating it. It flies the ``case2_ideal`` task's INTSM members
(the paper's cascade: eq. 6-10 backstepping, eq. 17-19 thrust and attitude, the command
filter, eq. 21-24 and the eq. 32 estimator, the eq. 4 mixer, Case 2's gusts and Table I's
torque) on the project's own ``BatchPlant`` three ways, on one thread, in one sitting:

- ``loop``: the project's closed loop (``fly_group``, recording, metrics left out of the
  timing: the loop's own wall time);
- ``compiled``: the same period written once on scalars and compiled by numba (the
  observation, both loops, the filter, the law, the mixer, the disturbance's xfrc, the row
  and the divergence screen, a loop over members), then ``Batch.step``; the reference and the
  disturbance's time functions are the project's, called once per period for the batch;
- ``step``: ``Batch.step`` with nothing between the steps;

and the rollout floor of ``bench_rollout_floor.py`` on the same members' models. It prints
us per member-period and each against the floor, and how far the compiled trajectories are
from the loop's (max |position difference|, m, and whether they are equal bit for bit).
The compiled period is a probe, not a second implementation of the laws for the package:
it covers one controller on one task.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np
from bench_batch_size import task_runs
from bench_rollout_floor import member_models, roll_out

from quad_vtol.scenario.checks import control_periods
from quad_vtol.sim.batch import fly_group, stack_forcing
from quad_vtol.sim.batch_plant import BatchPlant
from quad_vtol.sim.flight import Flight
from quad_vtol.sim.loop import RowMemory

ROOT = Path(__file__).resolve().parent.parent
ROW = 48          # values the compiled period records per member and period
TASK = "case2_ideal"
CHUNK = 16        # periods recorded member-last before the move (sim/loop.py's chunk)


def compiled_kernels():
    """The compiled period and screen (numba njit; imported here: numba is optional)."""
    import numba

    two_pi = 2.0 * math.pi

    @numba.njit(cache=False, fastmath=False)
    def period(k, t, qpos, qvel, ctrl, xfrc, adr, vadr, body, rot0, ref, force, torque,
               k1, k2, alpha, r, beta, ks, gain, mass, inertia, damping, drag, gup,
               p_over_q, h, fa, arm, ycoef, y_state, dy_state, dhat, chunk):
        n = qpos.shape[0]
        slot = k % chunk.shape[0]
        for i in range(n):
            x0, x1, x2 = qpos[i, adr], qpos[i, adr + 1], qpos[i, adr + 2]
            qw, qx, qy, qz = (qpos[i, adr + 3], qpos[i, adr + 4], qpos[i, adr + 5],
                              qpos[i, adr + 6])
            v0, v1, v2 = qvel[i, vadr], qvel[i, vadr + 1], qvel[i, vadr + 2]
            p, q, rr = qvel[i, vadr + 3], qvel[i, vadr + 4], qvel[i, vadr + 5]
            # kinematics.quat_to_euler, euler_rates
            phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
            sth = 2.0 * (qw * qy - qz * qx)
            sth = -1.0 if sth < -1.0 else (1.0 if sth > 1.0 else sth)
            theta = math.asin(sth)
            psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            sphi, cphi, cth = math.sin(phi), math.cos(phi), math.cos(theta)
            a = q * sphi + rr * cphi
            rates = (p + a * math.tan(theta), q * cphi - rr * sphi, a / cth)
            angles = (phi, theta, psi)
            pos, vel = (x0, x1, x2), (v0, v1, v2)
            # backstepping.tracking_errors, virtual_control (eq. 6-7, 10)
            u0 = u1 = u2 = 0.0
            for j in range(3):
                xi1 = pos[j] - ref[j]
                xi2 = (vel[j] - ref[3 + j]) + k1[j, i] * xi1
                u = (drag[j, i] * vel[j] + gup[j] + ref[6 + j]
                     - (k1[j, i] + k2[j, i]) * xi2 + (k1[j, i] * k1[j, i] - 1.0) * xi1)
                if j == 0:
                    u0 = u
                elif j == 1:
                    u1 = u
                else:
                    u2 = u
            # backstepping.thrust_and_attitude (eq. 17-19)
            norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            s, c = math.sin(ref[9]), math.cos(ref[9])
            ratio = (u0 * s - u1 * c) / (norm if norm > 1e-12 else 1e-12)
            ratio = -1.0 if ratio < -1.0 else (1.0 if ratio > 1.0 else ratio)
            command = (math.asin(ratio), math.atan2(u0 * c + u1 * s, u2), ref[9])
            thrust = mass[i] * norm
            tau = [0.0, 0.0, 0.0]
            for j in range(3):
                y, dy = y_state[j, i], dy_state[j, i]
                cmd = command[j]                                   # intsm.nearest_turn
                cmd = cmd - two_pi * math.floor((cmd - y) / two_pi + 0.5)
                ddy = fa[6] * (cmd - y) - fa[7] * dy               # CommandFilter.step
                y_state[j, i] = fa[0] * y + fa[1] * dy + fa[4] * cmd
                dy_state[j, i] = fa[2] * y + fa[3] * dy + fa[5] * cmd
                e1 = (angles[j] - y + math.pi) % two_pi - math.pi  # intsm.wrap_angle
                e2 = rates[j] - dy
                abs1, abs2 = abs(e1), abs(e2)                      # intsm.sliding_terms
                sign2 = float((e2 > 0.0) - (e2 < 0.0))
                abs1_r = math.pow(abs1, r[j, i])
                abs2_pq1 = math.pow(abs2, p_over_q - 1.0)
                sv = e1 + e1 * abs1_r / alpha[j, i] + sign2 * abs2 * abs2_pq1 / beta[j, i]
                g1 = 1.0 + (r[j, i] + 1.0) / alpha[j, i] * abs1_r
                g2 = beta[j, i] / p_over_q * sign2 * math.pow(abs2, 2.0 - p_over_q)
                g3 = p_over_q / beta[j, i] * abs2_pq1
                switching = ks[j, i] * float((sv > 0.0) - (sv < 0.0))   # 'sgn'
                d = dhat[j, i]
                tau[j] = (damping[j, i] * rates[j]
                          + inertia[j, i] * (ddy - g1 * g2) - switching - d)   # eq. 21
                dhat[j, i] = d + h * (gain[j, i] * sv * g3)                   # eq. 32
                chunk[slot, i, 16 + j] = sv
                chunk[slot, i, 19 + j] = d
                chunk[slot, i, 22 + j] = y
            # mixer.split (eq. 4 inverted; ideal rotors: no limits)
            fa_ = 0.25 * thrust
            fb = tau[0] / (4.0 * arm)
            fc = tau[1] / (4.0 * arm)
            fd = tau[2] / (4.0 * ycoef)
            f = (fa_ - fb - fc - fd, fa_ - fb + fc + fd, fa_ + fb + fc - fd,
                 fa_ + fb - fc + fd)
            for j in range(4):
                ctrl[i, rot0 + j] = f[j]
                chunk[slot, i, 25 + j] = f[j]
            # forcing: force world, torque body -> world (kinematics.rotate)
            vx, vy, vz = torque[0, i], torque[1, i], torque[2, i]
            cx, cy, cz = qy * vz - qz * vy, qz * vx - qx * vz, qx * vy - qy * vx
            ex, ey, ez = qy * cz - qz * cy, qz * cx - qx * cz, qx * cy - qy * cx
            xfrc[i, body, 0] = force[0, i]
            xfrc[i, body, 1] = force[1, i]
            xfrc[i, body, 2] = force[2, i]
            xfrc[i, body, 3] = vx + 2.0 * (qw * cx + ex)
            xfrc[i, body, 4] = vy + 2.0 * (qw * cy + ey)
            xfrc[i, body, 5] = vz + 2.0 * (qw * cz + ez)
            chunk[slot, i, 0] = t
            for j in range(3):
                chunk[slot, i, 1 + j] = pos[j]
                chunk[slot, i, 4 + j] = vel[j]
                chunk[slot, i, 7 + j] = angles[j]
                chunk[slot, i, 29 + j] = force[j, i]
                chunk[slot, i, 32 + j] = torque[j, i]
            chunk[slot, i, 10], chunk[slot, i, 11], chunk[slot, i, 12] = p, q, rr
            chunk[slot, i, 13], chunk[slot, i, 14], chunk[slot, i, 15] = thrust, tau[0], tau[1]
            chunk[slot, i, 35] = tau[2]
            for j in range(10):
                chunk[slot, i, 36 + j] = ref[j]

    @numba.njit(cache=False)
    def move(chunk, rows, k0, count):
        """The chunk's ``count`` periods (period-major) into each member's own table."""
        for i in range(chunk.shape[1]):
            for c in range(count):
                for j in range(chunk.shape[2]):
                    rows[i, k0 + c, j] = chunk[c, i, j]

    @numba.njit(cache=False)
    def screen(qpos, qvel, clock, adr, vadr, k, period_s, cos_limit, reach, discs, arms,
               hull, flagged):
        """plant.suspect: non-finite, tilt, ground strike (airframe.lowest), clock."""
        n = qpos.shape[0]
        for i in range(n):
            total = 0.0
            for j in range(7):
                total += qpos[i, adr + j]
            for j in range(6):
                total += qvel[i, vadr + j]
            qw, qx, qy, qz = (qpos[i, adr + 3], qpos[i, adr + 4], qpos[i, adr + 5],
                              qpos[i, adr + 6])
            bad = (total != total) or abs(total) == math.inf
            bad = bad or (1.0 - 2.0 * (qx * qx + qy * qy)) < cos_limit
            bad = bad or clock[i] < (k + 0.5) * period_s
            z = qpos[i, adr + 2]
            if not bad and z < reach:
                r0 = 2.0 * (qx * qz - qw * qy)
                r1 = 2.0 * (qy * qz + qw * qx)
                r2 = 1.0 - 2.0 * (qx * qx + qy * qy)
                low = math.inf
                for d in range(discs.shape[0]):     # centre(3) axis(3) radius half
                    nn = r0 * discs[d, 3] + r1 * discs[d, 4] + r2 * discs[d, 5]
                    hd = (z + r0 * discs[d, 0] + r1 * discs[d, 1] + r2 * discs[d, 2]
                          - discs[d, 6] * math.sqrt(max(1.0 - nn * nn, 0.0))
                          - discs[d, 7] * abs(nn))
                    low = min(low, hd)
                for e in range(arms.shape[0]):      # end0(3) end1(3) radius
                    h0 = r0 * arms[e, 0] + r1 * arms[e, 1] + r2 * arms[e, 2]
                    h1 = r0 * arms[e, 3] + r1 * arms[e, 4] + r2 * arms[e, 5]
                    low = min(low, z + min(h0, h1) - arms[e, 6])
                drop = 0.0                          # hull: centre(3) axes(9) half(3)
                for a in range(3):
                    drop += hull[12 + a] * abs(r0 * hull[3 + 3 * a] + r1 * hull[4 + 3 * a]
                                               + r2 * hull[5 + 3 * a])
                low = min(low, z + r0 * hull[0] + r1 * hull[1] + r2 * hull[2] - drop)
                bad = low < 0.0
            flagged[i] = bad

    return period, move, screen


def check_supported(flight: Flight) -> None:
    """Stop unless the flight is what the compiled period implements: the INTSM with the sgn
    law and its estimator from t = 0, no tilt limit, prefilter or projection bound, the eq. 18-19
    yaw of the reference; ideal rotors through an unlimited mixer; no aero, wind, Euler-rate
    damping, gyroscopic term or sensors (case2_ideal, as shipped)."""
    st, forcing = flight.controller.settings, flight.plant.forcing
    implemented = (
        flight.controller.kind == "intsm" and st.switching == "sgn" and st.estimator
        and st.estimator_start == 0.0 and st.max_tilt is None and st.yaw_frame == "reference"
        and st.reference_filter is None and st.position_loop == "xyz"
        and not flight.controller.bounded and not flight.mixer.limited
        and flight.plant.rotors.ideal and flight.plant.substeps == 1
        and forcing.aero is None and forcing.wind is None and forcing.euler_damping is None
        and forcing.inertia is None and not flight.scenario.sensors.enabled)
    if not implemented:
        raise SystemExit("the compiled period implements case2_ideal's INTSM as shipped; "
                         "this scenario differs")


def airframe_arrays(airframe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground-strike parts as arrays for the compiled screen: discs (4, 8: centre, axis,
    radius, half height), arms (4, 7: both ends, radius), hull (15: centre, axes, half
    sizes), m, body frame."""
    discs = np.array([(*d.centre, *d.axis, d.radius, d.half_height) for d in airframe.discs])
    arms = np.array([(*a.ends[0], *a.ends[1], a.radius) for a in airframe.arms])
    b = airframe.hull
    hull = np.array([*b.centre, *b.axes[0], *b.axes[1], *b.axes[2], *b.half])
    return discs, arms, hull


def rows3(values, n: int) -> np.ndarray:
    """(3, n) array of per-axis values (floats or (n,) arrays)."""
    out = np.empty((3, n))
    for j, v in enumerate(values):
        out[j] = v
    return out


def fly_compiled(flights: list, kernels, n_periods: int, rows: np.ndarray) -> float:
    """The members flown through the compiled period (loop wall, s), their rows recorded as
    the loop records them: period-major into a CHUNK-period chunk, moved into each member's
    own table ``rows`` (n, >= n_periods, ROW) every CHUNK periods."""
    period_kernel, move_kernel, screen_kernel = kernels
    n = len(flights)
    plant = BatchPlant([f.plant for f in flights], stack_forcing(flights))
    stacked = type(flights[0].controller).stacked([f.controller for f in flights])
    g, m, st = stacked.gains, stacked.model, stacked.settings
    filt = stacked.filter
    fa = np.array([filt._a00, filt._a01, filt._a10, filt._a11, filt._b0, filt._b1, filt._w2,
                   filt._2zw])
    mixer, reference = flights[0].mixer, flights[0].reference
    obs, _, _ = plant.observe()
    cstate = stacked.initial_state(obs, reference(0.0))
    y_state, dy_state, dhat = (np.array(cstate.y, float), np.array(cstate.dy, float),
                               np.array(cstate.law, float))
    k1, k2, alpha, r, beta, ks, gain, inertia, damping, drag = (
        rows3(v, n) for v in (g.k1, g.k2, g.alpha, g.r, g.beta, g.ks, g.gain, m.inertia,
                              m.angular_damping, m.drag_per_mass))
    mass = np.broadcast_to(np.asarray(m.mass, float), (n,)).copy()
    gup = np.array([float(np.mean(v)) for v in m.gravity_up])
    discs, arms, hull = airframe_arrays(plant.airframe)
    h = plant.handles
    adr, vadr, body = int(h.qpos_adr), int(h.qvel_adr), int(h.body)
    rot0 = plant._rotors.start
    chunk = np.zeros((CHUNK, n, ROW))
    flagged = np.zeros(n, bool)
    qpos, qvel, ctrl, xfrc, clock = (plant._qpos, plant._qvel, plant._ctrl, plant._xfrc,
                                     plant._clock)
    disturbance = plant.forcing.disturbance
    start = time.perf_counter()
    for k in range(n_periods):
        t = plant.period_time(k)
        ref = reference(t)
        refv = np.array((*ref.position, *ref.velocity, *ref.acceleration, ref.psi), float)
        force, torque = disturbance(t)
        period_kernel(k, t, qpos, qvel, ctrl, xfrc, adr, vadr, body, rot0, refv,
                      rows3(force, n), rows3(torque, n), k1, k2, alpha, r, beta, ks, gain,
                      mass, inertia, damping, drag, gup, st.p_over_q, st.period, fa,
                      mixer.arm, mixer.yaw_moment_coeff, y_state, dy_state, dhat, chunk)
        plant.batch.step(None)
        screen_kernel(qpos, qvel, clock, adr, vadr, k, plant.period, plant._cos_tilt_limit,
                      plant.airframe.reach, discs, arms, hull, flagged)
        if (k + 1) % CHUNK == 0 or k + 1 == n_periods:
            move_kernel(chunk, rows, k - k % CHUNK, k % CHUNK + 1)
        if flagged.any():
            raise SystemExit("a member failed: the probe flies members that complete")
    return time.perf_counter() - start


def fly_step_only(flights: list, n_periods: int) -> float:
    """``Batch.step`` alone (wall s): every member raised 1 m off its start and held at its
    hover force, as the floor's roll-out (in the air, no contact)."""
    plant = BatchPlant([f.plant for f in flights], stack_forcing(flights))
    hover = np.array([f.vehicle.mass * f.vehicle.gravity / 4.0 for f in flights])
    plant._ctrl[:, plant._rotors] = hover[:, None]
    plant._qpos[:, plant.handles.qpos_adr + 2] += 1.0
    plant.batch.forward()
    start = time.perf_counter()
    for _ in range(n_periods):
        plant.batch.step(None)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, default=160)
    parser.add_argument("--duration", type=float, default=6.0)   # the first gust: 4-6 s
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    try:
        import numba
    except ImportError:
        raise SystemExit("this probe needs numba: pip install numba") from None
    suite = ROOT / "scenarios" / "suites" / "robust.toml"
    seeds = task_runs(suite, TASK, args.duration)["intsm"]
    scenarios = [seeds[i % len(seeds)] for i in range(args.members)]
    n_periods = control_periods(args.duration, 1.0 / scenarios[0].controller.rate)

    def flights() -> list:
        return [Flight.mujoco(s) for s in scenarios]

    check_supported(flights()[0])

    t0 = time.perf_counter()
    kernels = compiled_kernels()
    rows = np.ones((args.members, n_periods, ROW))              # touched: warm, as RowMemory
    fly_compiled(flights()[:2], kernels, 2, rows[:2])          # compile
    print(f"numba {numba.__version__}: compiled in {time.perf_counter() - t0:.2f} s")
    memory = RowMemory()
    fly_group(flights(), duration=args.duration, memory=memory)   # warm the row memory
    member_periods = args.members * n_periods
    loop, compiled, step, floor = [], [], [], []
    models, states, hover, _ = member_models(scenarios)
    steps = n_periods                                          # one physics step a period
    for _ in range(args.repeats):
        results = fly_group(flights(), duration=args.duration, memory=memory)
        loop.append(results[0].metrics["wall_s"])
        # the loop's state rows (t, position, velocity, Euler angles, body rates), its
        # commanded thrust, torques and rotor forces and the disturbance (force world N,
        # torque body N m), laid out as the compiled rows
        loop_rows = np.array([np.hstack((res.trajectory.block("state"),
                                         res.trajectory.block("control")[:, [0, 1, 2, 3]],
                                         res.trajectory.block("control")[:, 7:11],
                                         res.trajectory.block("disturbance")[:, 0:6]))
                              for res in results])
        compiled.append(fly_compiled(flights(), kernels, n_periods, rows))
        step.append(fly_step_only(flights(), n_periods))
        floor.append(roll_out(models, states, hover, steps, batch=args.members, threads=1))
    per = {name: statistics.median(v) / member_periods * 1e6
           for name, v in (("loop", loop), ("compiled", compiled), ("step", step),
                           ("floor", floor))}
    print(f"{args.members} {TASK} intsm members, {n_periods} periods, "
          f"{args.repeats} repeats, one thread; us per member-period (median), x floor:")
    for name, value in per.items():
        print(f"  {name:9s} {value:7.2f} us   {value / per['floor']:5.2f}x")
    mine = rows[:, :, [*range(13), 13, 14, 15, 35, 25, 26, 27, 28, *range(29, 35)]]
    diff = np.abs(mine - loop_rows)
    print("compiled vs loop rows (state, wrench, rotor forces, disturbance): "
          f"max |diff| {diff.max():.3e}, bit-identical: {bool((diff == 0).all())}")


if __name__ == "__main__":
    main()
