"""The report's naturalness section: the prior's Plans against the interpolated path's and uniform
sampling's, paired seed by seed, on every measure of economy (issue 18).

From a ``natmo bench`` folder (``results.csv``, the Plans in ``plans/``) or a ``natmo demo`` folder
(``summary.json``), for each measure of :data:`NATURALNESS_MEASURES`, planned and (where the suite
validated) executed, and for each other sampler (:data:`OTHERS`): the paired differences
``prior - other`` over the seeds where both planned (:func:`paired`; executed: where both were also
executed to the end, ``validated``), their median, the share of seeds where the prior is lower, and
a verdict (:func:`verdict`: lower in the median and on >= :data:`TARGET_SHARE` of the seeds is the
issue's target). Then one plot of the relative differences per measure (:func:`difference_plot`)
and frames of the same step from each sampler's Plan side by side (:func:`step_frames`), rendered
headless with natmo's MuJoCo scenes; where rendering is unavailable the section says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from natmo.bench import markdown as md
from natmo.bench.sections import Section, figure_png, pyplot, read_rows
from natmo.envs import render
from natmo.envs.config import SimulatorConfig
from natmo.envs.course import env_class
from natmo.errors import NatmoError
from natmo.metrics import ResultRow
from natmo.robot import Robot
from natmo.world.measures import executed
from natmo.world.plan import Plan
from natmo.world.types import Sampler

__all__ = [
    "NATURALNESS_MEASURES",
    "TARGET_MEASURES",
    "OTHERS",
    "PRIOR",
    "TARGET_SHARE",
    "Paired",
    "read_rows",
    "paired",
    "all_pairs",
    "verdict",
    "pair_table",
    "section_verdict",
    "difference_plot",
    "frame_step",
    "middle_configuration",
    "render_configuration",
    "step_frames",
    "contact_sequence",
    "sequence_split",
    "naturalness_section",
]

#: The measures compared, in table order (each ``natmo.world.measures`` measure but the grasp load,
#: a margin to the grasps' bounds, not a cost of the motion).
NATURALNESS_MEASURES = (
    "torque_integral",
    "torque_per_metre",
    "cost_of_transport",
    "ang_mom_peak",
    "ang_mom_mean",
    "still_limb_travel",
    "joint_travel_arms",
    "joint_travel_legs",
    "joint_travel_torso",
    "base_tilt_max",
)
#: The measures the section's verdict is on: issue 18's four, and issue 32's torque integral per
#: metre walked or climbed (the Plans timed time-optimally: a longer path costs time, not only torque).
TARGET_MEASURES = ("torque_integral", "ang_mom_peak", "still_limb_travel", "joint_travel_arms", "torque_per_metre")
PRIOR = Sampler.PRIMITIVE
#: The samplers the prior is paired with: the interpolated stand-in path and uniform sampling.
OTHERS = (Sampler.INTERPOLATED, Sampler.UNIFORM)
#: The share of seeds on which the prior must be lower (with a lower median difference).
TARGET_SHARE = 0.75


def _key(row: ResultRow) -> tuple[str, int]:
    """What pairs two runs: ``(suite, seed)``."""
    return (row.suite, row.seed)


@dataclass(frozen=True)
class Paired:
    """A measure's values of the prior and one other sampler on the seeds where both have one.

    Attributes:
        column: The results column (``torque_integral`` or ``torque_integral_executed``).
        other: The other sampler.
        keys: ``(suite, seed)`` of each pair.
        prior, base: The prior's and the other sampler's values, pair by pair.
        other_runs: How many runs the other sampler has in the folder (0: it was not run).
        other_planned: ... and how many of them it planned.
    """

    column: str
    other: str
    keys: tuple[tuple[str, int], ...]
    prior: np.ndarray
    base: np.ndarray
    other_runs: int = 0
    other_planned: int = 0

    @property
    def n(self) -> int:
        return len(self.keys)

    @property
    def diff(self) -> np.ndarray:
        """``prior - other``, pair by pair."""
        return self.prior - self.base

    @property
    def relative(self) -> np.ndarray:
        """``(prior - other) / |other|`` (NaN where the other's value is 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.base != 0, self.diff / np.abs(self.base), np.nan)

    @property
    def median_diff(self) -> float:
        return float(np.median(self.diff)) if self.n else math.nan

    @property
    def share_lower(self) -> float:
        """The share of the pairs where the prior's value is strictly lower."""
        return float(np.mean(self.diff < 0)) if self.n else math.nan


def paired(
    rows: list[ResultRow], measure: str, other: str, *, executed_values: bool = False, prior: str = PRIOR
) -> Paired:
    """The prior's and ``other``'s values of ``measure`` on the seeds where both planned.

    A run counts where it planned (``success``) and its value is finite; with ``executed_values``
    the executed column is paired, over the runs that were also executed to the end (``validated``:
    a fall's executed measures cover part of the motion only).
    """
    column = executed(measure) if executed_values else measure

    def usable(r: ResultRow) -> bool:
        return r.success and (bool(r.validated) or not executed_values) and math.isfinite(r.value(column))

    def values(sampler: str) -> dict[tuple[str, int], float]:
        return {_key(r): r.value(column) for r in rows if r.sampler == sampler and usable(r)}

    mine, theirs = values(prior), values(other)
    keys = tuple(sorted(set(mine) & set(theirs)))
    runs = [r for r in rows if r.sampler == other]
    return Paired(
        column,
        other,
        keys,
        np.array([mine[k] for k in keys], float),
        np.array([theirs[k] for k in keys], float),
        other_runs=len(runs),
        other_planned=sum(r.success for r in runs),
    )


def verdict(p: Paired) -> str:
    """``lower`` (the target: median difference < 0 and the prior lower on >= 75 % of the pairs),
    ``not lower``, or why there is no verdict (no pairs)."""
    if p.n == 0:
        if p.other_runs == 0:
            return f"no pairs: {p.other} was not run"
        if p.other_planned == 0:
            return f"no pairs: {p.other} planned no seed"
        return "no pairs: no seed where both have a value"
    return "lower" if p.median_diff < 0 and p.share_lower >= TARGET_SHARE else "not lower"


def _has_executed(rows: list[ResultRow]) -> bool:
    return any(math.isfinite(r.value(executed(m))) for r in rows for m in NATURALNESS_MEASURES)


def all_pairs(rows: list[ResultRow]) -> dict[str, list[Paired]]:
    """Per other sampler, the :class:`Paired` of each measure, planned then (where any run was
    executed) executed, in :data:`NATURALNESS_MEASURES` order."""
    kinds = (False, True) if _has_executed(rows) else (False,)
    return {o: [paired(rows, m, o, executed_values=e) for e in kinds for m in NATURALNESS_MEASURES] for o in OTHERS}


def _g(value: float) -> str:
    return format(value, ".4g") if math.isfinite(value) else "—"


def pair_table(pairs: list[Paired]) -> list[str]:
    """The Markdown table of one comparison: a row per measure and kind (planned, executed)."""
    header = [
        "measure",
        "values",
        "pairs",
        "median prior",
        "median other",
        "median difference",
        "median relative",
        "prior lower",
        "verdict",
    ]
    rows = []
    for p in pairs:
        kind = "executed" if p.column.endswith("_executed") else "planned"
        measure = p.column.removesuffix("_executed")
        med = [float(np.median(v)) if p.n else math.nan for v in (p.prior, p.base)]
        rel = np.nanmedian(p.relative) if p.n and np.isfinite(p.relative).any() else math.nan
        lower = f"{int(round(p.share_lower * p.n))}/{p.n}" if p.n else "—"
        rel_text = f"{100 * rel:+.1f} %" if math.isfinite(rel) else "—"
        rows.append([measure, kind, p.n, _g(med[0]), _g(med[1]), _g(p.median_diff), rel_text, lower, verdict(p)])
    return md.table(header, rows)


def difference_plot(pairs: dict[str, list[Paired]]) -> bytes:
    """One PNG: per comparison a panel, per measure a strip of the seeds' relative differences
    ``(prior - other) / |other|`` [%] (planned dots, executed triangles), medians as bars, 0 marked."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(pairs), figsize=(5 * len(pairs), 4.2), sharey=True, squeeze=False)
    labels = list(NATURALNESS_MEASURES)
    for ax, (other, ps) in zip(axes[0], pairs.items(), strict=True):
        for p in ps:
            ex = p.column.endswith("_executed")
            y = labels.index(p.column.removesuffix("_executed")) + (0.18 if ex else -0.18)
            rel = 100 * p.relative[np.isfinite(p.relative)]
            if rel.size:
                jitter = np.linspace(-0.07, 0.07, rel.size) if rel.size > 1 else np.zeros(1)
                ax.scatter(
                    rel,
                    y + jitter,
                    s=14,
                    marker="^" if ex else "o",
                    c="tab:orange" if ex else "tab:blue",
                    alpha=0.7,
                    label="executed" if ex else "planned",
                )
                ax.plot([np.median(rel)] * 2, [y - 0.15, y + 0.15], c="k", lw=2)
            else:
                ax.text(0, y, "no pairs", fontsize=7, va="center", ha="center", color="0.4")
        ax.axvline(0, c="k", ls=":", lw=1)
        _relative_axis(ax, [100 * p.relative for p in ps])
        ax.set_title(f"prior - {other}, relative to {other}")
        ax.set_xlabel("relative difference [%] (< 0: the prior is lower)")
        handles, names = ax.get_legend_handles_labels()
        keep = {n: h for h, n in zip(handles, names, strict=True)}
        if keep:
            ax.legend(keep.values(), keep.keys(), fontsize=7, loc="lower right")
    axes[0][0].set_yticks(range(len(labels)), labels)
    axes[0][0].invert_yaxis()
    fig.tight_layout()
    return figure_png(fig)


def _relative_axis(ax, values: list[np.ndarray]) -> None:
    """Relative differences [%]: linear on [-100, 100] (a measure halved reads -50), logarithmic above."""
    from matplotlib.ticker import FixedLocator, FormatStrFormatter

    finite = np.concatenate([v[np.isfinite(v)] for v in values] + [np.zeros(1)])
    hi = max(50.0, float(finite.max()))
    ax.set_xscale("symlog", linthresh=100, linscale=2)
    ax.set_xlim(-105, hi * 1.25)
    ticks = [t for t in (-100, -50, 0, 50, 100, 1000, 10000) if t <= hi * 1.25]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(FixedLocator([]))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%+g"))


def frame_step(plans: dict[str, Any]) -> int | None:
    """The step the frames show: the first index at which every Plan has a step making the same
    contact change (kind and contact), preferring one that places a limb (``add``: the limb moves
    through the step, where a ``remove`` step only shifts the weight); None where there is none."""
    n = min((len(p.steps) for p in plans.values()), default=0)
    same = [k for k in range(n) if len({(p.steps[k].change.kind, p.steps[k].change.name) for p in plans.values()}) == 1]
    if not same:
        return None
    first = next(iter(plans.values()))
    return next((k for k in same if first.steps[k].change.kind == "add"), same[0])


def middle_configuration(step) -> np.ndarray:
    """The step's path sample nearest the middle of its time span."""
    t = np.asarray(step.times, float)
    return np.asarray(step.path, float)[int(np.argmin(np.abs(t - 0.5 * (t[0] + t[-1]))))]


def render_configuration(plan, q: np.ndarray, *, camera: str = "track", width: int = 480, height: int = 400):
    """An RGB frame of the Plan's robot at configuration ``q`` in the Plan's terrain scene (headless).

    Raises:
        RenderError: Rendering is unavailable here.
    """
    import mujoco

    robot = plan.load_robot() if plan.robot else Robot.load("hrp2")
    terrain = plan.terrain_object()
    env = env_class(terrain)(robot=robot, terrain=terrain, simulator=SimulatorConfig(reset_noise_scale=0.0))
    renderer = None
    try:
        robot.to_mujoco(q, env.data)
        mujoco.mj_forward(env.model, env.data)
        renderer = render.OffscreenRenderer(env.model, env.data, width=width, height=height, camera=camera)
        return renderer.render()
    finally:
        if renderer is not None:
            renderer.close()
        env.close()


def _frame_plans(folder: Path, rows: list[ResultRow]) -> tuple[tuple[str, int] | None, dict[str, Path]]:
    """The seed whose planned runs cover the most of the compared samplers (the smallest such seed),
    and those runs' Plan files."""
    found: dict[tuple[str, int], dict[str, Path]] = {}
    for r in rows:
        if r.sampler in (PRIOR, *OTHERS) and r.success and r.plan:
            found.setdefault(_key(r), {})[r.sampler] = folder / r.plan
    if not found:
        return None, {}
    key = min(found, key=lambda k: (-len(found[k]), k))
    order = [s for s in (PRIOR, *OTHERS) if s in found[key]]
    return key, {s: found[key][s] for s in order}


def step_frames(folder: Path, rows: list[ResultRow]) -> tuple[bytes | None, list[str]]:
    """Frames of the same step from each sampler's Plan side by side (one PNG), and the lines that say
    which seed and step they show, or why there are none (no Plans, no common step, no rendering)."""

    key, files = _frame_plans(folder, rows)
    if key is None:
        return None, ["- frames: no planned run has a Plan file in the folder; no frames."]
    try:
        plans = {s: Plan.load(f) for s, f in files.items()}
    except NatmoError as exc:
        return None, [f"- frames: a Plan file cannot be read ({exc}); no frames."]
    k = frame_step(plans)
    ran = {r.sampler for r in rows}
    missing = [f"{s} ({'did not plan it' if s in ran else 'not run'})" for s in (PRIOR, *OTHERS) if s not in plans]
    where = f"seed {key[1]}" + (f" of `{key[0]}`" if key[0] else "")
    absent = f"; no Plan at this seed of {', '.join(missing)}" if missing else ""
    if k is None:
        return None, [f"- frames: the Plans of {where} share no step with the same contact change; no frames."]
    change = plans[next(iter(plans))].steps[k].change
    line = (
        f"- frames: {where}, step {k + 1} ({change.kind} {change.name}"
        + (f" on {change.target}" if change.target else "")
        + f"), each Plan's path sample nearest the middle of the step, camera `track`{absent}."
    )
    ok, why = render.rendering_available()  # looked up at call time (tests replace it)
    if not ok:
        return None, [line, f"- frames not rendered: rendering is unavailable here ({why})."]
    try:
        images = {s: render_configuration(p, middle_configuration(p.steps[k])) for s, p in plans.items()}
    except NatmoError as exc:
        return None, [line, f"- frames not rendered: {exc}"]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(images), figsize=(3.6 * len(images), 3.5), squeeze=False)
    for ax, (s, img) in zip(axes[0], images.items(), strict=True):
        ax.imshow(img)
        ax.set_title(s)
        ax.axis("off")
    fig.tight_layout()
    return figure_png(fig), [line]


def contact_sequence(plan) -> tuple[tuple[str, str, str], ...]:
    """A Plan's contact changes in order: ``(kind, limb, target)`` of each step."""
    return tuple((str(st.change.kind), st.change.name, str(st.change.target)) for st in plan.steps)


def sequence_split(rows: list[ResultRow], sequences: dict, other: str) -> str | None:
    """One line: on how many of the seeds where both planned (and both Plans were read) the prior and
    ``other`` took the same contact sequence, and on how many of those and of the others the prior's
    planned value of each target measure is lower (``sequences``: ``(suite, seed), sampler`` ->
    :func:`contact_sequence`). None where no seed has both sequences."""
    keys = [
        k for k in paired(rows, "torque_integral", other).keys if (k, PRIOR) in sequences and (k, other) in sequences
    ]
    if not keys:
        return None
    same = {k for k in keys if sequences[(k, PRIOR)] == sequences[(k, other)]}

    def counts(subset: set) -> str:
        parts = []
        for m in TARGET_MEASURES:
            p = paired(rows, m, other)
            lower = [d < 0 for k, d in zip(p.keys, p.diff, strict=True) if k in subset]
            parts.append(f"{m} {sum(lower)}/{len(lower)}")
        return ", ".join(parts)

    rest = set(keys) - same
    return (
        f"- contact sequences, prior vs {other}: the same on {len(same)} of the {len(keys)} seeds both planned; "
        f"there the prior is lower on {counts(same) if same else 'none'}; on the {len(rest)} others on "
        f"{counts(rest) if rest else 'none'} (planned values; the verdict is on every pair)."
    )


def _sequences(folder: Path, rows: list[ResultRow]) -> dict:
    """The contact sequence of every planned run whose Plan file can be read."""
    out = {}
    for r in rows:
        if r.success and r.plan and r.sampler in (PRIOR, *OTHERS):
            try:
                out[(_key(r), r.sampler)] = contact_sequence(Plan.load(folder / r.plan))
            except NatmoError:
                continue
    return out


_TITLE = "Naturalness: the prior's Plans against the interpolated path and uniform sampling"
_CLAIM = (
    "Motion optimized offline for torque and angular momentum makes the planned motion natural (target, "
    "issues 18 and 32: paired seed by seed, the prior's Plans lower than the interpolated stand-in's on the "
    "torque integral, peak |L|, still-limb travel, arm travel and the torque integral per metre walked or "
    "climbed, in the median of the differences and on >= 75 % of the seeds, planned and executed, every Plan "
    "timed time-optimally under its torque and contact limits; and lower than uniform sampling's wherever "
    "uniform plans). The cost of transport (positive joint work over m g d) is reported beside them."
)


def section_verdict(pairs: dict[str, list[Paired]]) -> tuple[str, list[str]]:
    """The section's verdict on the target measures, and a line per comparison saying why: "not run"
    where the folder has no run of the interpolated stand-in, which the target is judged against."""
    lines, ok, judged_on = [], True, True
    for other, ps in pairs.items():
        target = [p for p in ps if p.column.removesuffix("_executed") in TARGET_MEASURES]
        if target and target[0].other_runs == 0:
            lines.append(f"- prior vs {other}: {other} was not run in this folder: no pairs.")
            judged_on = judged_on and other != Sampler.INTERPOLATED  # the target is judged against the stand-in
            continue
        if all(p.n == 0 for p in target):
            planned = target[0].other_planned if target else 0
            why = f"{other} planned no seed" if planned == 0 else f"no seed where both {other} and the prior planned"
            lines.append(f"- prior vs {other}: {why}: no pairs, nothing compared.")
            ok = ok and other == Sampler.UNIFORM  # "lower than uniform's wherever uniform plans"
            continue
        judged = [p for p in target if p.n or other != Sampler.UNIFORM]  # uniform's: wherever it has pairs
        missed = [p for p in judged if verdict(p) != "lower"]
        text = f"- prior vs {other}: lower on {len(judged) - len(missed)} of the {len(judged)} target rows"
        if len(judged) < len(target):
            text += f" ({len(target) - len(judged)} more without pairs, not judged)"
        if missed:
            text += "; not: " + ", ".join(_miss(p) for p in missed)
        lines.append(text + ".")
        ok = ok and not missed
    if not judged_on:
        return "not run", lines
    return ("reproduced" if ok else "not reproduced"), lines


def _miss(p: Paired) -> str:
    kind = "executed" if p.column.endswith("_executed") else "planned"
    name = f"{p.column.removesuffix('_executed')} {kind}"
    if p.n == 0:
        return f"{name} (no pairs)"
    return f"{name} (lower on {int(round(p.share_lower * p.n))}/{p.n}, median difference {_g(p.median_diff)})"


def naturalness_section(folder: Path | None) -> Section:
    """The section from a bench or demo folder (``None``: not run)."""
    if folder is None:
        return Section(_TITLE, _CLAIM, "not run", ["Pass `--bench DIR` (a `natmo bench` folder)."])
    rows = read_rows(folder)
    if not any(r.sampler == PRIOR for r in rows):
        return Section(_TITLE, _CLAIM, "not run", [f"`{folder}` has no run of the prior (`{PRIOR}`)."])
    pairs = all_pairs(rows)
    result, findings = section_verdict(pairs)
    body = [
        f"From `{folder}`. Differences prior (`{PRIOR}`) minus the other sampler, seed by seed, over the seeds "
        "where both planned (executed values: where both Plans were also executed to the end in MuJoCo). "
        "Verdict per row: lower = median difference < 0 and the prior lower on >= 75 % of the pairs.",
        "",
        *findings,
    ]
    sequences = _sequences(folder, rows)
    body += [line for other in OTHERS if (line := sequence_split(rows, sequences, other)) is not None]
    for other, ps in pairs.items():
        body += ["", f"Prior minus {other}:", "", *pair_table(ps)]
    png, frame_lines = step_frames(folder, rows)
    body += ["", *frame_lines]
    figures = [("paired relative differences, prior minus each sampler, per measure", difference_plot(pairs))]
    if png is not None:
        figures.append(("the same step from each sampler's Plan", png))
    return Section(_TITLE, _CLAIM, result, body, figures)
