"""The markdown of the MuJoCo convergence study (``docs/mujoco_convergence.md``): the table of the
variants (`markdown`) and the single measurements (`measurements_markdown`)."""

from __future__ import annotations

from mujoco_model.convergence_measurements import RAMP_DURATION_S, RAMP_PARAMS, RAMP_START
from mujoco_model.convergence_variants import TURN_START, TURN_U, TURN_WINDOW
from robot.params import Params


def _ev(x) -> str:
    return "none" if x is None else f"t = {x[0]:.3f} s ({x[1]})"


def measurements_markdown(ms: dict) -> list[str]:
    """The single measurements (`convergence_measurements.measurements`) as markdown lines."""
    return ["## Single measurements quoted in docs/mujoco_model.md", "",
            *_statics_lines(ms), *_chatter_lines(ms), *_liftoff_lines(ms), *_spin_and_reaction_lines(ms)]


def _statics_lines(ms: dict) -> list[str]:
    """Statics, mass mapping, coasting, the straight run, the locked-wheel current, the rolling radius."""
    mp = ms["mass"]
    c = ms["coast"]
    c6 = ms["coast_condim6"]
    st = ms["straight"]
    lines = [
        f"* settled height of A: {ms['settled_z_A']:.8f} m (r = {Params().r} m: the wheels sink "
        f"{(Params().r - ms['settled_z_A']) * 1e6:.2f} um); pitch moment of the two "
        f"hinge reactions of the rolling resistance 2 delta Ns = {ms['hinge_moment'][0]:.4f} N m against "
        f"M g a = {ms['hinge_moment'][1]:.3f} N m; rotor/wheel gyroscopic ratio n Jry / Jky = "
        f"{ms['rotor_gyro_ratio']:.3f}.",
        f"* mass mapping (paper parameters): chassis mass {mp.chassis_mass:.4g} kg at "
        f"({mp.chassis_com[0]:.5f}, {mp.chassis_com[1]:.1f}, {mp.chassis_com[2]:.5f}) m from A, principal "
        f"inertia ({mp.chassis_inertia[0]:.5f}, {mp.chassis_inertia[1]:.5f}, {mp.chassis_inertia[2]:.5f}) kg m^2; "
        f"wheel inertia ({mp.wheel_inertia[0]:.3g}, {mp.wheel_inertia[1]:.3g}, {mp.wheel_inertia[2]:.3g}) kg m^2; "
        f"armature {mp.armature:.3g} kg m^2.",
        f"* coasting from 1 m/s, motors disconnected: deceleration {c[0]:.6f} m/s^2 against "
        f"-(delta/r)(N1+N2)/m = {c[1]:.6f} m/s^2 (relative difference {c[2]:+.1e}); std of N1 {c[3]:.1e} N.",
        f"* the same with condim 6 rolling friction: deceleration {c6[0]:.5f} against {c6[1]:.5f} m/s^2 "
        f"(relative difference {c6[0] / c6[1] - 1:+.1e}); std of N1 {c6[2]:.3g} N, peak-to-peak {c6[3]:.3g} N "
        f"(static load {Params().Ns:.4g} N); with the former solimp: std of N1 "
        f"{ms['coast_condim6_former'][0]:.3g} N, peak-to-peak {ms['coast_condim6_former'][1]:.3g} N.",
        f"* straight run (U1 = U2 = U0, 5 s) against the closed form: max |dV| = {st[0]:.2e} m/s (final V "
        f"{st[1]:.4f} m/s), max |di| = {st[2]:.2e} A after 2 ms; N1 + N2 exceeds 2 Ns by up to {st[3]:.3f} N "
        f"(load transfer from the caster under traction); longitudinal creep <= {st[4]:.1e} m/s.",
        "* locked-wheel voltage step (2 V), max |i - U/R (1 - exp(-R t/L))| over 2 ms, and i at 2 ms: "
        + "; ".join(f"{k}: {e:.1e} A, i = {i:.4g} A" for k, (e, i) in ms["locked"].items()) + ".",
    ]
    rk = ms["rolling_radius"]
    cc = ms["straight_creep_compliance"]
    lines.append(f"* kinematic rolling radius at the end of the straight run: V / mean(phidot) = {rk[0]:.7f} m against "
                 f"r = {Params().r} m and r - penetration / 2 = {rk[2]:.7f} m (penetration {rk[1] * 1e6:.2f} um; "
                 f"longitudinal slip {rk[3]:.2e} m/s at Fx1 = {rk[4]:.3f} N); creep compliance measured by "
                 f"`robot.onsets` on that run: longitudinal {cc['wheel1_long_m_s_per_N']:.3g} m/s per N.")
    return lines


def _chatter_lines(ms: dict) -> list[str]:
    """The sliding inner wheel's chatter and the quasi-static turn ramp's."""
    lines = []
    lines.append("* sliding inner wheel (h = 0.375 m, f = 0.7, U = 6 +- 3t V from 2 m/s): first `sliding_onset` of "
                 "wheel 2; std of N2 (about a quadratic trend) while rolling (t = 2.5..2.9 s) and while wheel 2 "
                 "slides (t = 3.3..3.6 s); in the sliding window: fraction of rows with N2 < 1 % Ns, range of N2, "
                 "mean longitudinal slip speed of wheel 2, roll-moment balance error of the mean N1 - N2 against "
                 "M h a_y / l + Omega Jky (phi1dot + phi2dot) / l; first `liftoff` of wheel 2: "
                 + "; ".join(f"{k}: onset {_ev(c['onset'])}, std {c['std_roll']:.3g} N / {c['std_slide']:.3g} N, "
                             f"{c['zero_frac']:.3f}, {c['N2_range'][0]:.3g}..{c['N2_range'][1]:.4g} N, "
                             f"{c['vslip']:.3g} m/s, {c['roll_balance_err']:+.2e}, liftoff "
                             + ("none" if c["liftoff"] is None else f"t = {c['liftoff']:.3f} s")
                             for k, c in ms["sliding_chatter"].items()) + ".")
    rp = ms["ramp"]
    lines.append(f"* quasi-static turn ramp (h = {RAMP_PARAMS['h']} m, f = {RAMP_PARAMS['f']}, open-loop "
                 f"`ramp_voltages`, rolling start V = {RAMP_START[0]} m/s, Omega = {RAMP_START[1]} rad/s, "
                 f"{RAMP_DURATION_S} s): the default's first `sliding_onset` is wheel {rp['ref_wheel']} "
                 f"({rp['ref_kind']}) at t = {rp['t_ref']:.3f} s; from then to the end, per wheel, the fraction of "
                 "logged rows with N_k < 1 % Ns and the largest N_k; the measured radius V / Omega and V Omega at "
                 "that instant; the first row with a wheel below 1 % Ns; the onset events; the settled "
                 "penetration r - z_A; wall time:")
    for k, v in rp["variants"].items():
        evs = ", ".join(f"{kind} {w}{'' if sub is None else ' ' + sub} {t:.3f} s" for t, kind, w, sub in v["events"])
        lines.append(f"  * {k}: N1 {v['zero_frac'][0]:.3f} / max {v['N_max'][0]:.4g} N, N2 {v['zero_frac'][1]:.3f} / "
                     f"max {v['N_max'][1]:.4g} N ({v['rows']} rows; at the onset N = {v['N_at_ref'][0]:.3f}, "
                     f"{v['N_at_ref'][1]:.3f} N); radius {v['radius_at_ref']:.4f} m, V Omega "
                     f"{v['VOmega_at_ref']:.3f} m/s^2; first N_k < 1 % Ns: "
                     + ("none" if v["first_low"] is None else f"t = {v['first_low']:.3f} s")
                     + f"; events: {evs or 'none'}; rows without any MuJoCo contact of wheel 1 / 2: "
                     f"{v['no_contact_frac'][0]:.3f} / {v['no_contact_frac'][1]:.3f}; penetration "
                     f"{v['penetration'] * 1e6:.2f} um; wall {v['wall_s']:.2f} s.")
    lines.append("  * the former law with one other setting changed (same window; larger of the two wheels' "
                 "fractions of rows with N_k < 1 % Ns, largest N_k): "
                 + "; ".join(f"{k}: {z:.3f}, {mx:.4g} N" for k, (z, mx) in rp["former_with"].items()) + ".")
    return lines


def _liftoff_lines(ms: dict) -> list[str]:
    """Lift-off and roll-over."""
    lines = []
    lines.append("* lift-off and roll-over (h = 0.375 m, f = 2, a = 0.05 m, U = 6 +- 2t V from 2 m/s): first "
                 "`saturation` (wheel, lateral share), first `sliding_onset` (wheel, kind, utilisation), first "
                 "`liftoff`, first row with N2 < 1 % Ns, lateral acceleration of C1 10 ms before the lift-off "
                 "and its largest value after it, later lift-off/touchdown events, after the lift-off the "
                 "fraction of rows with N2 < 1 % Ns and the smallest N1; largest N2 between its first dip "
                 "below 1 % Ns and the lift-off; roll at 4.5 s and largest |roll|:")
    for k, v in ms["liftoff"].items():
        sat, sl, lo = v["saturation"], v["sliding"], v["liftoff"]
        lines.append(
            f"  * {k}: saturation " + ("none" if sat is None else f"wheel {sat[1]} t = {sat[0]:.3f} s "
                                       f"(share {sat[2]:.2f})")
            + "; sliding_onset " + ("none" if sl is None else f"wheel {sl[1]} {sl[2]} t = {sl[0]:.3f} s "
                                    f"(utilisation {sl[3]:.3f})")
            + "; liftoff " + ("none" if lo is None else f"wheel {lo[1]} t = {lo[0]:.3f} s")
            + "; first N2 < 1 % Ns " + ("none" if v["first_N2_low"] is None else f"t = {v['first_N2_low']:.3f} s")
            + ("" if v["ay_before"] is None else f"; a_y {v['ay_before']:.3f} m/s^2 before, max "
               f"{v['ay_after_max']:.3f} after")
            + "; later: " + (", ".join(f"{kind} {w} {t:.3f} s" for t, kind, w in v["later"]) or "none")
            + ("" if v["N2_zero_after"] is None else f"; after lift-off N2 < 1 % Ns in {v['N2_zero_after']:.2f} "
               f"of the rows, min N1 {v['N1_after_min']:.3f} N")
            + ("" if v["N2_max_between"] is None else f"; N2 up to {v['N2_max_between']:.3f} N before the lift-off")
            + f"; roll at 4.5 s {v['roll_end']:.4g} rad, max |roll| {v['roll_max']:.4g} rad.")
    return lines


def _spin_and_reaction_lines(ms: dict) -> list[str]:
    """Wheels spinning on a slippery floor; where the rolling-resistance reaction goes."""
    lines = []
    lines.append("* wheels spinning on a slippery floor (f = 0.05, U1 = U2 = 6 V, t = 0.1..0.5 s): fraction of "
                 "rows with N1 < 1 % Ns, range and std of N1, mean longitudinal slip speed, mean height of A "
                 "above its height at rest, onset events: "
                 + "; ".join(f"{k}: {v['zero_frac']:.3f}, {v['N1_min']:.4g}..{v['N1_max']:.4g} N, std "
                             f"{v['N1_std']:.3g} N, {v['vslip']:.3g} m/s, {v['dz'] * 1e6:+.2f} um, "
                             f"{', '.join(v['events']) or 'none'}" for k, v in ms["spin"].items()) + ".")
    lines.append("* coasting from 1 m/s, mean N1 and caster load by where the rolling-resistance reaction goes: "
                 + "; ".join(f"{k}: {a:.4f} N, {b:.4f} N" for k, (a, b) in ms["reaction"].items())
                 + f" (statics: {Params().Ns:.4f} N, {Params().N_caster_static:.4f} N).")
    return lines


HEADER = ("| variant | static wheel err | static caster err | roll err (M h a_y / l) | roll err (+ gyro) | "
          "lat. creep m/s | long. creep m/s | N chatter N | contacts/wheel | mj_step/s | run steps/s |")


def fmt_row(r: dict) -> str:
    """One variant as a row of the table (HEADER)."""
    if "error" in r:
        return f"| {r['name']} | failed: {r['error']} |"
    return (f"| {r['name']} | {r['static_wheel_err']:.1e} | {r['static_caster_err']:.1e} | "
            f"{r['roll_err']:+.2e} | {r['roll_gyro_err']:+.1e} | {r['creep_lat']:.2e} | {r['creep_long']:.1e} | "
            f"{r['chatter']:.1e} | {r['contacts'][0]}-{r['contacts'][1]} | {r['mj_steps_per_s']:.0f} | "
            f"{r['run_steps_per_s']:.0f} |")


def markdown(res: dict) -> str:
    """The study's result (`convergence.study`) as the markdown of docs/mujoco_convergence.md."""
    lines = [*_intro(res), *_tables(res), *_reading(res), *measurements_markdown(res["ms"])]
    return "\n".join(lines) + "\n"


def _intro(res: dict) -> list[str]:
    """Title, the settings in force and what the table's metrics are."""
    p = Params()
    return [
        "# MuJoCo model: convergence study of the solver settings",
        "",
        "Generated by `python -m mujoco_model.convergence` (do not edit by hand). Paper parameters;",
        "each row changes one setting of the defaults `MujocoSettings()`:",
        "",
        "```",
        *(f"{k} = {v}" for k, v in res["settings"].items()),
        "```",
        "",
        "Onsets (`sliding_onset`, `saturation`, `liftoff`, `touchdown`) are detected by `robot/onsets.py` "
        "with `OnsetSettings()`:",
        "",
        "```",
        *(f"{k} = {v}" for k, v in res["onset_settings"].items()),
        "```",
        "",
        "Metrics: *static err*: relative error of the wheel loads against Ns = "
        f"{p.Ns:.4f} N and of the caster load against {p.N_caster_static:.4f} N after settling; "
        f"*roll err*: quasi-steady turn (U1 = {TURN_U[0]} V, U2 = {TURN_U[1]} V, rolling start V = "
        f"{TURN_START[0]} m/s, Omega = {TURN_START[1]} rad/s, averages over t = {TURN_WINDOW[0]}..{TURN_WINDOW[1]} s),"
        " relative error of the measured N1 - N2 against the roll-moment balance of the rigid robot "
        "M h a_y / l (a_y: measured lateral acceleration of C1), and against that balance plus the wheels' "
        "spin gyroscopic moment Omega Jky (phi1dot + phi2dot) / l; *creep*: largest contact-point slip "
        "speed of a wheel that should not slip, lateral and longitudinal; *N chatter*: standard deviation "
        "of N1, N2 about a quadratic trend in the window; *contacts/wheel*: MuJoCo contacts per wheel "
        "(min-max); *mj_step/s*: MuJoCo steps per second of `mj_step` alone; *run steps/s*: of the whole "
        "run including the Python control loop and logging.",
        "",
    ]


def _tables(res: dict) -> list[str]:
    """The table of the variants, the timestep convergence, the cost of logging, the s-curve run."""
    rows = res["rows"]
    d = rows[0]
    return [
        HEADER,
        "|" + "---|" * 11,
        *(fmt_row(r) for r in rows),
        "",
        f"In the default run the turn has V = {d['V']:.3f} m/s, Omega = {d['Omega']:.3f} rad/s, "
        f"a_y = {d['ay']:.3f} m/s^2, N1 - N2 = {d['dN']:.4f} N, largest friction utilisation "
        f"{d['util_max']:.3f}.",
        "",
        "## Timestep convergence (change at t = 5 s against timestep 1e-4 s)",
        "",
        "| variant | dV m/s | dN1 N |",
        "|---|---|---|",
        *(f"| {r['name']} | {r['dV_finest']:+.2e} | {r['dN1_finest']:+.2e} |" for r in rows if "dV_finest" in r),
        "",
        "## Cost of logging (best of 5 interleaved wall times of the stepping loop, 500 Hz log vs none)",
        "",
        "| run | no log s | 500 Hz log s | ratio |",
        "|---|---|---|---|",
        *(f"| {k} | {a:.3f} | {b:.3f} | {c:.2f} |" for k, (a, b, c) in res["logging"].items()),
        "",
        f"The paper's s-curve run ({res['s_curve_sim_s']:.2f} s simulated) takes {res['s_curve_wall_s']:.2f} s "
        "of wall time with the defaults. In it: max |roll| "
        f"{res['s_curve']['max_abs_roll_rad']:.2e} rad, max friction utilisation {res['s_curve']['max_util']:.3f}, "
        f"max slip_margin_eq8 {res['s_curve']['max_slip_margin']:.3f}, wheel loads "
        f"{res['s_curve']['N_range'][0]:.3f}..{res['s_curve']['N_range'][1]:.3f} N, max lateral creep "
        f"{res['s_curve']['max_abs_vslip_lat']:.2e} m/s, events: {', '.join(res['s_curve']['events'])}.",
        "",
    ]


def _reading(res: dict) -> list[str]:
    """How to read the table: what the differences between the rows are (and are not)."""
    rows = res["rows"]
    d = rows[0]
    p = Params()
    by = {r["name"]: r for r in rows}
    return [
        "## Reading the table",
        "",
        f"* The roll balance without the gyroscopic term is off by {d['roll_err']:+.2%} in every row: that "
        f"is physics the simple balance leaves out (wheel spin gyroscopics), not solver error; with it the "
        f"default's error is {d['roll_gyro_err']:+.1e}, against -penetration / (2 h) = "
        f"{-(p.r - res['ms']['settled_z_A']) / (2 * p.h):+.2e} (settled penetration "
        f"{(p.r - res['ms']['settled_z_A']) * 1e6:.2f} um): MuJoCo's contact point sits midway between the "
        "surfaces, half the penetration below the floor, so the lateral forces act on a lever arm "
        "h - penetration / 2 (the balance uses h).",
        f"* Lateral creep is set by the contact time constant (solref): {by['solref 0.001 s']['creep_lat']:.2e} m/s "
        f"at 0.001 s, {d['creep_lat']:.2e} at the default 0.002 s, {by['solref 0.004 s']['creep_lat']:.2e} at "
        f"0.004 s, {by['solref 0.02 s (MuJoCo default)']['creep_lat']:.2e} at 0.02 s; it hardly depends on "
        "impratio or noslip. Mean lateral creep against V Omega dmax timeconst / 2 (the speed at which "
        "the contact's velocity damping b = 2 / (dmax timeconst) balances the lateral acceleration V Omega "
        "of the wheel's contact point, which MuJoCo's velocity-level friction constraint does not see): "
        + ", ".join(f"{r['name']}: {r['creep_lat_mean']:.3e} vs {r['creep_pred']:.3e}" for r in rows
                    if r['name'].startswith('solref') or r['name'] == 'default')
        + "; measured minus predicted: "
        + ", ".join(f"{r['name']}: {r['creep_lat_mean'] - r['creep_pred']:+.2e}" for r in rows
                    if r['name'].startswith(('solref', 'solimp')) or r['name'] == 'default') + " m/s.",
        f"* Cylinder wheels give {by['wheel cylinder']['contacts'][0]}-{by['wheel cylinder']['contacts'][1]} "
        "contacts per wheel; sphere and ellipsoid give one.",
        f"* condim 6 rolling friction: normal-force chatter {by['rolling condim6'].get('chatter', float('nan')):.2g} N "
        f"(default {d['chatter']:.1e} N), lateral creep "
        f"{by['rolling condim6'].get('creep_lat', float('nan')):.2g} m/s, roll balance (+ gyro) "
        f"{by['rolling condim6'].get('roll_gyro_err', float('nan')):+.1e}.",
        "* Creep compliance of the turn's wheels as measured by `robot.onsets` (median |v_slip| / |F| "
        "where a wheel rolls far inside its friction circle; the reference of the sliding threshold), "
        "longitudinal / lateral, m/s per N: "
        + "; ".join(f"{r['name']}: {r['creep_compliance']['wheel1_long_m_s_per_N']:.3g} / "
                    f"{r['creep_compliance']['wheel1_lat_m_s_per_N']:.3g}" for r in rows
                    if "creep_compliance" in r and (r["name"] == "default" or r["name"].startswith(("solimp",
                                                                                                   "impratio"))))
        + ".",
        "* Onset events in the turn (any row other than `end` and `line_lost`): "
        + ("; ".join(f"{r['name']}: {', '.join(k for k in r['events'] if k not in ('end', 'line_lost'))}"
                     for r in rows if any(k not in ("end", "line_lost") for k in r.get("events", [])))
           or "none") + ".",
        "",
    ]
