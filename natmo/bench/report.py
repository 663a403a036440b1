"""``natmo report``: the paper's claims, reproduced with numbers, as Markdown and one HTML page.

Sections: the 1-DOF arm (Figs. 3-5), the reaching comparison (Fig. 6), Table I and the automatic
coordinate choice, the walking step (Fig. 7), the ladder-climbing primitives (Fig. 8), the
planner comparison (primitive prior vs uniform sampling) from a benchmark or demo folder, and
the naturalness of the prior's Plans against the other samplers', paired seed by seed
(:mod:`natmo.bench.naturalness`). Each
claim is stated with whether natmo reproduces it and the figures behind the verdict. The HTML
page is self-contained: its figures are embedded as PNG data; videos are linked beside it.
"""

from __future__ import annotations

import base64
import html
import math
import time
from pathlib import Path

import numpy as np

from natmo import checks
from natmo.bench import markdown as md
from natmo.bench.naturalness import naturalness_section
from natmo.bench.sections import Section, figure_png, pyplot, read_rows
from natmo.errors import ConfigError
from natmo.io import atomic_write_bytes
from natmo.metrics import ResultRow
from natmo.primitives.arm1dof import optimize_arm
from natmo.primitives.climbing import CLIMB_ORDER, check_feasibility, climbing_step
from natmo.primitives.reaching import compare_reaching
from natmo.primitives.sensitivity import choose_coordinates, sensitivity_table
from natmo.primitives.walking import walking_metrics, walking_step
from natmo.robot import Robot, Stance, coordinates_for
from natmo.robot.config import resolve_robot_config
from natmo.robot.roles import role_joint, table1_columns
from natmo.world.terrain import load_terrain
from natmo.world.types import Sampler

__all__ = ["Section", "build_report", "figure_png", "pyplot", "read_rows"]


def arm_section() -> Section:

    free, grav = optimize_arm(gravity=False), optimize_arm(gravity=True)
    ok = free.overshoot < 1e-6 and grav.overshoot > np.radians(5)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(free.times, np.degrees(free.theta), label="no gravity")
    ax.plot(grav.times, np.degrees(grav.theta), label="gravity")
    ax.axhline(45, ls=":", c="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("theta [deg from hanging]")
    ax.legend()
    fig.tight_layout()
    return Section(
        "1-DOF arm (Figs. 3-5)",
        "Torque minimization moves the arm straight toward the goal without gravity, and not under gravity.",
        "reproduced" if ok else "not reproduced",
        [
            "Rod 1 m, 2 kg, from 90 deg to 45 deg (0 = hanging down) in 1 s, min integral tau^2.",
            f"- without gravity: overshoot beyond the goal interval {np.degrees(free.overshoot):.2f} deg",
            f"- with gravity: overshoot {np.degrees(grav.overshoot):.1f} deg, sagging to "
            f"{np.degrees(grav.lowest):.1f} deg; largest deviation from the gravity-free path "
            f"{np.degrees(np.abs(grav.theta - free.theta).max()):.1f} deg",
        ],
        [("theta(t) of the torque-optimal motions", figure_png(fig))],
    )


def reaching_section(*, quick: bool, robot_name: str = "hrp2") -> Section:

    robot = Robot.load(robot_name)
    kw = {"maxiter": 30, "samples": 10} if quick else {"maxiter": 100}
    out = compare_reaching(robot, **kw)
    twist = {n: m.chest_twist for n, (_, m) in out.items()}
    ok = min(twist, key=twist.get) == "os_accel"
    rows = md.table(
        ["objective", "chest twist [deg]", "hand deviation", "joint travel [rad]", "iterations", "time [s]"], []
    )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3))
    for name, (res, m) in out.items():
        cells = [name, f"{np.degrees(m.chest_twist):.1f}", f"{m.hand_deviation:.3f}", f"{m.joint_travel:.2f}"]
        rows.append(md.row([*cells, res.iterations, f"{res.seconds:.1f}"]))
        ax.plot(res.times, np.degrees(res.q[:, 7 + robot.joint_index(role_joint(robot, "waist_yaw"))]), label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("waist yaw [deg]")
    ax.legend()
    fig.tight_layout()
    return Section(
        "Reaching (Fig. 6)",
        "Minimizing the operational-space acceleration (eq. 8) twists the chest least; gravity-compensated torque "
        "and joint acceleration twist it more.",
        "reproduced" if ok else "not reproduced",
        [
            "Feet fixed, horizontal CoG fixed, eta2 = (z_g, phi_b, q_b, p_rh), 5 via points, SLSQP"
            + (" (quick settings: 10 samples, 30 iterations)." if quick else "."),
            "",
            *rows,
        ],
        [("waist yaw during the reach", figure_png(fig))],
    )


def table1_section(robot_name: str = "hrp2") -> Section:

    robot = Robot.load(robot_name)
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    coords = coordinates_for(robot, stance, arms="joints")
    table = sensitivity_table(robot, stance, coords, q)
    cols, prescribed = table1_columns(robot)
    tau_c, l_c = choose_coordinates(table, candidates=[n for n in coords.names if n not in prescribed])
    rows = md.table(["", *cols], [["tau'tau", *(f"{table.column(c)[0]:.4g}" for c in cols)]])
    for k, label in enumerate(("Lx", "Ly", "Lz")):
        rows.append(md.row([label, *(f"{table.column(c)[1 + k]:.3g}" for c in cols)]))
    ok = tau_c.names[0] == "com_z"
    return Section(
        "Table I: relevant coordinates",
        "The vertical CoG position most affects the torque; the body inclination most affects the angular momentum.",
        "reproduced" if ok and l_c.names[0] in ("body_roll", "body_pitch") else "not reproduced",
        [*rows, "", f"- automatic choice, {tau_c}", f"- automatic choice, {l_c}"],
    )


def walking_section(robot_name: str = "hrp2") -> Section:

    robot = Robot.load(robot_name)
    t0 = time.perf_counter()
    opt = walking_step(robot, side="left", optimize=True)
    base = walking_step(robot, side="left", optimize=False)
    secs = time.perf_counter() - t0
    mo, mb = walking_metrics(robot, opt), walking_metrics(robot, base)
    keys = [
        ("knee_mean_deg", "stance knee mean [deg]"),
        ("arm_swing_right_deg", "right shoulder swing p-p [deg]"),
        ("arm_swing_left_deg", "left shoulder swing p-p [deg]"),
        ("L_peak", "|L| peak"),
        ("L_mean", "|L| mean"),
        ("torque_integral", "integral tau'tau dt"),
    ]
    rows = md.table(
        ["figure", "optimized", "without the objectives"], [[lab, f"{mo[k]:.3g}", f"{mb[k]:.3g}"] for k, lab in keys]
    )
    ok = mo["knee_mean_deg"] < mb["knee_mean_deg"] and max(mo["arm_swing_right_deg"], mo["arm_swing_left_deg"]) > max(
        mb["arm_swing_right_deg"], mb["arm_swing_left_deg"]
    )
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3))
    knee = 7 + robot.joint_index(role_joint(robot, "right_knee"))
    sh = 7 + robot.joint_index(role_joint(robot, "right_shoulder_pitch"))
    for step, label in ((opt, "optimized"), (base, "baseline")):
        axes[0].plot(step.result.times, np.degrees(step.result.q[:, knee]), label=label)
        axes[1].plot(step.result.times, np.degrees(step.result.q[:, sh]), label=label)
    axes[0].set_title("stance knee [deg]")
    axes[1].set_title("right shoulder pitch [deg]")
    axes[0].legend()
    fig.tight_layout()
    return Section(
        "Walking step (Fig. 7)",
        "Instantaneous minimization of the torque (over z_c) and of the angular momentum (over the body and arm "
        "set) stretches the knees and swings the body and arms about the CoG.",
        "reproduced" if ok else "not reproduced",
        [f"One left step, both variants computed in {secs:.1f} s.", "", *rows],
        [("knee and shoulder during the step", figure_png(fig))],
    )


def climbing_section(robot_name: str = "hrp2") -> Section:

    robot = Robot.load(robot_name)
    n = len(load_terrain("ladder").ladder.rungs)
    ladder = load_terrain("ladder", offsets=np.zeros(n)).ladder
    rows = md.table(["limb", "min equilibrium margin", "max contact error", "joint-limit violation [rad]"], [])
    ok = True
    for limb in CLIMB_ORDER:
        f = check_feasibility(robot, climbing_step(robot, ladder, limb=limb))
        ok &= f["min_margin"] >= 0 and f["max_contact_error"] < 1e-4 and f["max_limit_violation"] <= 1e-9
        rows.append(
            md.row([limb, f"{f['min_margin']:.4f}", f"{f['max_contact_error']:.1e}", f"{f['max_limit_violation']:.1e}"])
        )
    return Section(
        "Climbing primitives (Fig. 8)",
        "A ladder-climbing motion by instantaneous optimization with static friction at each contact.",
        "reproduced" if ok else "not reproduced",
        [
            "Each limb moves up one rung of an even ladder while the other three hold; static equilibrium with "
            "friction pyramids, grasp bounds and torque limits checked at every via point.",
            "",
            *rows,
        ],
    )


def planner_section(folder: Path | None) -> Section:
    claim = (
        "Sampling around the primitives' nominal paths needs far fewer samples than uniform sampling and "
        "avoids needless arm and leg motion (target: >= 10x fewer samples at equal or better success)."
    )
    if folder is None:
        return Section(
            "Planner: primitive prior vs uniform sampling",
            claim,
            "not run",
            ["Pass `--bench DIR` (a `natmo bench` folder) or `--demo DIR` (a `natmo demo` folder)."],
        )
    by: dict[str, list[ResultRow]] = {}
    for r in read_rows(folder):
        by.setdefault(r.sampler, []).append(r)
    table, med = [], {}
    for s, rs in by.items():
        ok = [r for r in rs if r.success]
        ms, ma, ml = (float(np.median([_number(r.value(k)) for r in ok])) if ok else math.nan for k in _PLANNER_KEYS)
        med[s] = (len(ok), len(rs), ms, ma, ml)
        table.append([s, f"{len(ok)}/{len(rs)}", _num(ms, ".0f"), _num(ma, ".1f"), _num(ml, ".1f")])
    header = ["sampler", "planned", "median samples", "median arm travel [rad]", "median leg travel [rad]"]
    verdict, findings = _planner_verdict(med)
    lines = [*md.table(header, table), *([""] + findings if findings else [])]
    return Section("Planner: primitive prior vs uniform sampling", claim, verdict, [f"From `{folder}`.", "", *lines])


_PLANNER_KEYS = ("samples", "joint_travel_arms", "joint_travel_legs")


def _number(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _num(value: float, fmt: str) -> str:
    return format(value, fmt) if math.isfinite(value) else "—"


def _planner_verdict(med: dict[str, tuple]) -> tuple[str, list[str]]:
    """The planner claim's verdict and the lines that say why, from per sampler (solved, runs, median
    samples, arm travel, leg travel); a sampler that solved nothing has no median, and is said so."""
    if Sampler.PRIMITIVE not in med or Sampler.UNIFORM not in med:
        return "not run", []
    (np_, n_p, sp, ap, _), (nu, n_u, su, au, _) = med[Sampler.PRIMITIVE], med[Sampler.UNIFORM]
    success = f"- success: the prior solved {np_} of {n_p}, uniform sampling {nu} of {n_u}"
    if np_ == 0:
        why = "the prior solved none" + (", uniform sampling solved some" if nu else ", nor did uniform sampling")
        return "not reproduced", [success, f"- {why}: no sample comparison (see the runs' rows in the folder)."]
    if nu == 0:  # better success at any sample count: the target holds in its strong sense
        return "reproduced", [
            success,
            f"- samples: uniform sampling solved none, so there is no ratio; the prior's median is {sp:.0f}",
            f"- arm travel: prior {ap:.1f} rad; uniform sampling has no plan to measure",
        ]
    ratio = su / sp if sp > 0 else math.inf
    ok = np_ * n_u >= nu * n_p and ratio >= 10 and ap <= au
    lines = [
        f"- samples: uniform / prior = {ratio:.1f} (target >= 10; medians {su:.0f} / {sp:.0f})",
        success,
        f"- arm travel: prior {ap:.1f} rad, uniform {au:.1f} rad",
    ]
    if not ok:
        lines.append("- the target is missed on at least one count above (see the runs' rows in the folder).")
    return ("reproduced" if ok else "not reproduced"), lines


def build_report(
    out: str | Path, *, bench: str | Path | None = None, quick: bool = False, only=None, robot: str = "hrp2"
) -> Path:
    """Compute every section and write ``report.md`` and ``report.html`` into ``out``.

    Args:
        out: Output folder.
        bench: A ``natmo bench`` or ``natmo demo`` folder for the planner section.
        quick: Cheaper reaching optimization (for smoke runs).
        only: Names of the sections to compute (``arm``, ``reaching``, ``table1``, ``walking``,
            ``climbing``, ``planner``, ``naturalness``); default all.
        robot: Shipped robot name or robot YAML path of the reaching, Table I, walking and climbing sections.
    """

    out = checks.writable_dir("out", out)  # created only once every input is checked and computed
    makers = {
        "arm": arm_section,
        "reaching": lambda: reaching_section(quick=quick, robot_name=robot),
        "table1": lambda: table1_section(robot),
        "walking": lambda: walking_section(robot),
        "climbing": lambda: climbing_section(robot),
        "planner": lambda: planner_section(None if bench is None else Path(bench)),
        "naturalness": lambda: naturalness_section(None if bench is None else Path(bench)),
    }

    resolve_robot_config(robot)  # an unknown robot fails before any section runs
    names = list(makers) if only is None else list(only)
    bad = [n for n in names if n not in makers]
    if bad:
        raise ConfigError(f"unknown report section(s) {bad}; choose from {list(makers)}")
    if bench is not None and not any((Path(bench) / f).is_file() for f in ("results.csv", "summary.json")):
        raise ConfigError(f"--bench {bench}: not a natmo bench folder (results.csv) or demo folder (summary.json)")
    if bench is not None and {"planner", "naturalness"} & set(names):
        read_rows(Path(bench))  # a file that does not read is refused before any section runs
    sections = []
    for name in names:
        t0 = time.perf_counter()
        print(f"report: {name} ...", flush=True)
        sections.append(makers[name]())
        print(f"report: {name}: {sections[-1].verdict} ({time.perf_counter() - t0:.1f} s)", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    text = _markdown(sections, out)
    atomic_write_bytes(out / "report.md", text.encode())
    atomic_write_bytes(out / "report.html", _html(sections).encode())
    return out


def _markdown(sections: list[Section], out: Path) -> str:
    lines = [
        "# natmo: the paper's results, reproduced",
        "",
        *md.table(["claim", "verdict"], [[s.title, s.verdict] for s in sections]),
    ]
    for i, s in enumerate(sections):
        lines += ["", f"## {s.title}", "", f"**Paper:** {s.claim}", "", f"**natmo:** {s.verdict}", "", *s.body]
        for j, (caption, png) in enumerate(s.figures):
            name = f"fig_{i}_{j}.png"
            atomic_write_bytes(out / name, png)
            lines += ["", f"![{caption}]({name})"]
    return "\n".join(lines) + "\n"


def _md_to_html(lines: list[str]) -> str:
    """The few Markdown forms the sections use: tables, bullets, paragraphs, inline code."""
    out, table = [], []

    def inline(t: str) -> str:
        t = html.escape(t)
        parts = t.split("`")
        return "".join(f"<code>{p}</code>" if k % 2 else p for k, p in enumerate(parts))

    def flush():
        if table:
            rows = [md.split_row(r) for r in table if not set(r.strip()) <= set("|-")]
            head, body = rows[0], rows[1:]
            out.append("<table><tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr>")
            out.extend("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in body)
            out.append("</table>")
            table.clear()

    for line in lines:
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.startswith("- "):
            out.append(f"<ul><li>{inline(line[2:])}</li></ul>")
        elif line:
            out.append(f"<p>{inline(line)}</p>")
    flush()
    return "\n".join(out)


def _html(sections: list[Section]) -> str:
    css = (
        "body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}table{border-collapse:collapse;"
        "margin:.5em 0}td,th{border:1px solid #bbb;padding:.2em .5em;font-size:.9em}.reproduced{color:#070}"
        ".not{color:#a00}figure{margin:1em 0}img{max-width:100%}"
    )
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>natmo report</title><style>{css}</style>"
        "</head><body><h1>natmo: the paper's results, reproduced</h1><table><tr><th>claim</th><th>verdict</th></tr>"
    ]
    for s in sections:
        cls = "reproduced" if s.verdict == "reproduced" else "not"
        parts.append(f"<tr><td>{html.escape(s.title)}</td><td class='{cls}'>{html.escape(s.verdict)}</td></tr>")
    parts.append("</table>")
    for s in sections:
        cls = "reproduced" if s.verdict == "reproduced" else "not"
        parts.append(
            f"<section><h2>{html.escape(s.title)}</h2><p><b>Paper:</b> {html.escape(s.claim)}</p>"
            f"<p><b>natmo:</b> <span class='{cls}'>{html.escape(s.verdict)}</span></p>"
        )
        parts.append(_md_to_html(s.body))
        for caption, png in s.figures:
            data = base64.b64encode(png).decode()
            parts.append(
                f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{data}'>"
                f"<figcaption>{html.escape(caption)}</figcaption></figure>"
            )
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)
