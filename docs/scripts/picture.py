"""The picture of the README and the home page: frames of a Plan executed in MuJoCo, side by side.

    MUJOCO_GL=egl python docs/scripts/picture.py PLAN.json [--out docs/climb.png] [--frames 6]

Validates the Plan (``natmo.envs.validate``, the Plan's own timing) with a video of the run, and
tiles ``--frames`` frames evenly spaced over it into one PNG (under 1 MB). Refuses to write a
picture of a run that does not succeed. Needs a headless OpenGL backend (EGL or OSMesa).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image

from natmo.envs import validate

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plan", type=Path)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "climb.png")
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--camera", default="oblique")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=400)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "run.mp4"
        report = validate(args.plan, video=video, fps=5, width=args.width, height=args.height, camera=args.camera)
        if not report.success:
            raise SystemExit(f"{args.plan}: the validation failed ({report.failures}); no picture of it")
        if report.video is None:
            raise SystemExit(f"no video: {report.video_message}")
        frames = iio.imread(video)  # (n, height, width, 3)
    picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
    strip = np.concatenate([frames[k] for k in picks], axis=1)
    image = Image.fromarray(strip).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    image.save(args.out, optimize=True)
    size = args.out.stat().st_size
    print(
        f"wrote {args.out} ({size / 1e3:.0f} kB): frames {picks.tolist()} of {len(frames)} "
        f"(5 per second) of {args.plan.name}, {report.simulated_time:.1f} s simulated, "
        f"base rise {report.base_rise:.3f} m",
        file=sys.stderr,
    )
    if size > 1_000_000:
        raise SystemExit(f"{args.out}: {size} bytes, over 1 MB")


if __name__ == "__main__":
    main()
