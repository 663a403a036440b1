"""The primitive library: computed primitives as versioned files, and their build from specs.

A :class:`Primitive` holds its name and kind, the contact schedule with the stances' contact
placements, the coordinates it used, the objective and parameters, the nominal joint trajectory
``path`` (``(K, nq)`` Pinocchio configurations) at ``times``, the costs and solver statistics, and
what the planner needs to adapt it to actual terrain: ``anchor_contact`` (a contact held
throughout), its placement ``anchor_pose`` when the path was computed, and ``moving_contact``
(the planner moves the base by ``actual_anchor * anchor_pose^-1`` and projects onto the actual
stance).

Each primitive is one file ``<folder>/<name>.json`` (format ``natmo-primitive``, version
:data:`PRIMITIVE_VERSION`) written atomically with :func:`natmo.io.write_versioned_json`; reading
refuses with :class:`~natmo.errors.LibraryError` a file that is corrupt, of another format or
version, made for another robot model, or inconsistent (path shape, times).

A :class:`PrimitiveLibrary` is such a folder. :func:`build_primitive` computes a primitive from a
:class:`~natmo.primitives.spec.PrimitiveSpec`; the builder of each kind is in :data:`BUILDERS`
(``walking`` and ``climbing`` from :mod:`natmo.primitives.builders`, ``weight_shift`` and
``reaching`` from their modules; :func:`register_builder` adds others). :class:`Primitive`,
:class:`PrimitiveStats`, the file format's constants and the builders' helpers
(:func:`stance_poses`, :func:`primitive_stats`) are :mod:`natmo.primitives.primitive`'s, and
:func:`climbing_terrain` is :mod:`natmo.primitives.builders`', re-exported here.
Adding a primitive computed elsewhere::

    lib = PrimitiveLibrary(folder, robot)
    lib.add(Primitive(name="reach", kind="reaching", path=q, times=t, anchor_contact="left_foot",
                      anchor_pose=pose, moving_contact="right_hand", robot_hash=robot.model_hash, ...))
    lib.save()

The default folder is ``$NATMO_CACHE/primitives/<robot hash>`` with ``NATMO_CACHE`` defaulting to
``~/.cache/natmo``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from natmo.errors import ConfigError, LibraryError, NatmoError
from natmo.primitives.builders import build_climbing_primitive, build_walking_primitive, climbing_terrain
from natmo.primitives.primitive import (
    PRIMITIVE_FORMAT,
    PRIMITIVE_VERSION,
    Primitive,
    PrimitiveStats,
    primitive_stats,
    stance_poses,
)
from natmo.primitives.reaching import build_reaching_primitive
from natmo.primitives.spec import PrimitiveSpec, builtin_specs, load_spec
from natmo.primitives.weight_shift import build_weight_shift_primitive

if TYPE_CHECKING:
    from natmo.robot import Robot

__all__ = [
    "stance_poses",
    "primitive_stats",
    "Primitive",
    "PrimitiveStats",
    "PrimitiveLibrary",
    "PRIMITIVE_FORMAT",
    "PRIMITIVE_VERSION",
    "BUILDERS",
    "register_builder",
    "builder_for",
    "build_primitive",
    "default_library_dir",
    "shipped_library",
    "library_for",
    "climbing_terrain",
]

# Revision of the builders' algorithms: bump it when a change to the optimization should make
# every library file out of date (the spec digest covers the spec and its resolved parameters).
BUILD_REVISION = 9


def build_digest(spec: PrimitiveSpec) -> str:
    """What a library file records to tell whether it is up to date for ``spec``."""
    return f"r{BUILD_REVISION}-{spec.digest}"


def default_library_dir(robot: Robot) -> Path:
    """``$NATMO_CACHE/primitives/<robot hash>`` (``NATMO_CACHE`` defaults to ``~/.cache/natmo``)."""
    base = Path(os.environ.get("NATMO_CACHE", Path.home() / ".cache" / "natmo"))
    return base / "primitives" / robot.model_hash


class PrimitiveLibrary:
    """A folder of primitive files for one robot model.

    Args:
        folder: The folder (created on save).
        robot: The robot; files for another model are refused.
    """

    def __init__(self, folder: str | Path, robot: Robot):
        self.folder = Path(folder)
        self.robot = robot
        self._items: dict[str, Primitive] = {}

    def file(self, name: str) -> Path:
        return self.folder / f"{name}.json"

    def load(self) -> PrimitiveLibrary:
        """Read every ``*.json`` in the folder.

        Raises:
            LibraryError: A missing folder or a refused file (the message names it and why).
        """
        if not self.folder.is_dir():
            raise LibraryError(f"{self.folder}: primitive library folder not found (run `natmo primitives build`)")
        for path in sorted(self.folder.glob("*.json")):
            prim = Primitive.load(path, robot=self.robot)
            self._items[prim.name] = prim
        return self

    def save(self) -> list[Path]:
        """Write every primitive (atomically, one file each)."""
        return [p.save(self.file(p.name)) for p in self._items.values()]

    def add(self, primitive: Primitive, *, save: bool = False) -> None:
        """Add (or replace) a primitive.

        Raises:
            LibraryError: A failed primitive, or one made for another robot model.
        """
        if not primitive.success:
            raise LibraryError(f"primitive {primitive.name!r} failed and is not stored: {primitive.stats.failures[:3]}")
        if primitive.robot_hash != self.robot.model_hash:
            raise LibraryError(
                f"primitive {primitive.name!r} was made for robot model {primitive.robot_hash}, "
                f"not {self.robot.model_hash}"
            )
        self._items[primitive.name] = primitive
        if save:
            primitive.save(self.file(primitive.name))

    def get(self, name: str) -> Primitive:
        """The named primitive (from memory, else from its file).

        Raises:
            LibraryError: No such primitive, or its file is refused.
        """
        if name not in self._items:
            path = self.file(name)
            if not path.is_file():
                raise LibraryError(f"no primitive {name!r} in {self.folder}; it has {self.names()}")
            self._items[name] = Primitive.load(path, robot=self.robot)
        return self._items[name]

    def names(self) -> list[str]:
        """Names of the primitives in memory and in the folder."""
        on_disk = {p.stem for p in self.folder.glob("*.json")} if self.folder.is_dir() else set()
        return sorted(set(self._items) | on_disk)

    def __contains__(self, name: str) -> bool:
        return name in self.names()

    def is_up_to_date(self, spec: PrimitiveSpec) -> bool:
        """Whether the folder holds a readable file for ``spec`` built from the same spec content."""
        try:
            prim = Primitive.load(self.file(spec.name), robot=self.robot)
        except LibraryError:
            return False
        return prim.spec_digest == build_digest(spec) and prim.success

    def build(
        self,
        specs: Iterable[PrimitiveSpec],
        *,
        force: bool = False,
        progress: Callable[[str, str], None] | None = None,
    ) -> dict[str, str]:
        """Build the specs' primitives into the folder, skipping up-to-date files.

        Args:
            specs: The specs.
            force: Rebuild even when up to date.
            progress: Called with ``(name, status)`` after each primitive.

        Returns:
            Name -> ``"up to date"``, ``"built in X s"``, ``"failed: ..."`` or ``"skipped: ..."``.
        """
        out: dict[str, str] = {}
        for spec in specs:
            if not force and self.is_up_to_date(spec):
                status = "up to date"
            elif builder_for(spec.kind) is None:
                status = f"skipped: no builder registered for kind {spec.kind!r}"
            else:
                t0 = time.perf_counter()
                try:
                    prim = build_primitive(self.robot, spec)
                except NatmoError as exc:
                    status = f"failed: {exc}"
                else:
                    if prim.success:
                        self.add(prim, save=True)
                        status = f"built in {time.perf_counter() - t0:.1f} s"
                    else:
                        status = f"failed: {prim.stats.failures[:2]}"
            out[spec.name] = status
            if progress is not None:
                progress(spec.name, status)
        return out


# ---------------------------------------------------------------------------------------- builders
#: The builder of each primitive kind a spec may state (``builder(robot, spec) -> Primitive``);
#: :func:`register_builder` adds or replaces one.
BUILDERS: dict[str, Callable[[Robot, PrimitiveSpec], Primitive]] = {
    "walking": build_walking_primitive,
    "climbing": build_climbing_primitive,
    "weight_shift": build_weight_shift_primitive,
    "reaching": build_reaching_primitive,
}


def register_builder(kind: str, builder: Callable[[Robot, PrimitiveSpec], Primitive]) -> None:
    """Register the function that computes primitives of a kind (``builder(robot, spec) -> Primitive``)."""
    BUILDERS[kind] = builder


def builder_for(kind: str) -> Callable[[Robot, PrimitiveSpec], Primitive] | None:
    """The builder of a kind (:data:`BUILDERS`), or None."""
    return BUILDERS.get(kind)


def build_primitive(robot: Robot, spec: PrimitiveSpec) -> Primitive:
    """Compute the primitive a spec describes.

    Returns:
        The primitive; ``success`` is False (with the solver's reasons in ``stats.failures``)
        when some via point failed.

    Raises:
        ConfigError: Unknown kind (no builder) or bad parameters.
        InfeasibleError: A stance out of reach.
    """
    builder = builder_for(spec.kind)
    if builder is None:
        raise ConfigError(f"{spec.source}: no builder registered for kind {spec.kind!r} (have {sorted(BUILDERS)})")
    prim = builder(robot, spec)
    prim.spec_digest = build_digest(spec)
    return prim


def shipped_library(robot: Robot, *, folder: str | Path | None = None, progress=None):
    """The shipped primitives (``configs/primitives/*.yaml``) in ``folder``, built where missing or stale.

    Args:
        robot: The robot.
        folder: Library folder (default :func:`default_library_dir`).
        progress: Called with ``(name, status)`` after each primitive.

    Returns:
        ``(library, statuses)``: the loaded :class:`PrimitiveLibrary` and name -> build status.
    """
    lib = PrimitiveLibrary(folder if folder is not None else default_library_dir(robot), robot)
    specs = [load_spec(p, robot=robot) for p in builtin_specs()]
    statuses = lib.build(specs, progress=progress)
    return lib.load(), statuses


def library_for(robot: Robot, folder: str | Path | None = None, *, progress=None):
    """The library a command plans with: the cache's shipped primitives, built there when missing or
    stale (``folder`` None), or an explicit folder as it is -- never rebuilt in place.

    Args:
        robot: The robot.
        folder: An explicit library folder (``--library DIR``), or None for the cache.
        progress: Called with ``(name, status)`` after each primitive.

    Returns:
        ``(library, statuses)`` as :func:`shipped_library`'s (an explicit folder's are ``"loaded"``).

    Raises:
        LibraryError: An explicit folder that is missing, holds no primitive file, or one that is
            refused (truncated, corrupt, made for another robot model).
    """
    if folder is None:
        return shipped_library(robot, progress=progress)
    lib = PrimitiveLibrary(folder, robot).load()
    if not lib.names():
        raise LibraryError(f"{lib.folder}: no primitive file in this library folder (natmo primitives build --out DIR)")
    statuses = {name: "loaded" for name in lib.names()}
    if progress is not None:
        for name, status in statuses.items():
            progress(name, status)
    return lib, statuses
