"""The video of a Plan validation (:attr:`natmo.envs.validation.ValidateOptions.video`): MuJoCo's
offscreen frames of the simulation, streamed to a file, with the contact and grasp forces drawn."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from natmo.envs.render import OffscreenRenderer, RenderError
from natmo.io import AtomicWrite

if TYPE_CHECKING:
    from natmo.envs.simulator import Simulator
    from natmo.envs.validation_types import ValidateOptions

__all__ = ["ValidationVideo", "open_video"]


class ValidationVideo:
    """Streams frames to a temporary file beside the target (constant memory) and renames it at the end."""

    def __init__(
        self, sim: Simulator, path: Path, *, fps: int, width: int, height: int, camera: str, contact_forces: bool
    ):
        import imageio.v2 as imageio

        self.path, self.fps, self.frames = path, fps, 0
        self.contact_forces = contact_forces
        self.force_scale = 2.0 / (sim.robot.mass * 9.81)  # the robot's weight: a 2 m arrow
        if contact_forces:  # MuJoCo draws a force f as an arrow of length f * map.force / meanmass
            sim.model.vis.map.force = self.force_scale * float(sim.model.stat.meanmass)
            sim.model.vis.scale.forcewidth = 0.04
            sim.model.vis.rgba.contactforce = (1.0, 0.25, 0.1, 1.0)
        self.renderer = OffscreenRenderer(
            sim.model, sim.data, width=width, height=height, camera=camera, contact_forces=contact_forces
        )
        self.every = max(1, int(round(1.0 / (fps * sim.model.opt.timestep))))
        self.target = AtomicWrite(path)  # the frames stream into target.tmp
        self.tmp = str(self.target.tmp)
        if path.suffix.lower() == ".gif":
            self.writer = imageio.get_writer(self.tmp, mode="I", duration=1.0 / fps, loop=0)
        else:
            self.writer = imageio.get_writer(self.tmp, fps=fps, macro_block_size=8)

    def maybe(self, sim: Simulator, k: int, grasp_forces: dict | None = None) -> None:
        """Add a frame at the ``k``-th physics step if one is due (``grasp_forces``: hand -> weld force)."""
        if k % self.every == 0:
            arrows = []
            if self.contact_forces and grasp_forces:  # the welds' forces on the hands (world axes), in blue
                for hand, f in grasp_forces.items():
                    p = sim.site_position(hand)
                    arrows.append((p, p + self.force_scale * f, (0.2, 0.5, 1.0, 1.0)))
            self.writer.append_data(self.renderer.render(arrows=arrows))
            self.frames += 1

    def abort(self) -> None:
        """Close the video and delete it (a validation that ended in an error)."""
        self.frames = 0
        self.finish()

    def finish(self) -> Path | None:
        """Close the video; rename it over the target if it has frames (else delete it)."""
        self.renderer.close()
        try:
            self.writer.close()
            if self.frames:
                return self.target.commit()
            return None
        finally:
            self.target.discard()


def open_video(sim: Simulator, opts: ValidateOptions) -> tuple[ValidationVideo | None, str]:
    """The video writer (or None) and why there is none where one was asked for."""
    if opts.video is None:
        return None, ""
    try:
        writer = ValidationVideo(
            sim,
            Path(opts.video),
            fps=opts.fps,
            width=opts.width,
            height=opts.height,
            camera=opts.camera,
            contact_forces=opts.contact_forces,
        )
    except RenderError as exc:
        return None, str(exc)
    return writer, ""
