"""Files natmo writes: atomic, versioned, tied to the robot model they were made for.

Every file is JSON with a header ``{"format": NAME, "version": N, "robot_hash": H, ...}``. It is
written to a temporary file in the same folder and renamed over the target, so a reader never
sees half a file. Reading checks the format name, the version and (when asked) the robot hash,
and refuses a stale, corrupt or mismatched file with a :class:`~natmo.errors.LibraryError` that
says which and why.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from natmo.errors import ConfigError, LibraryError

__all__ = [
    "AtomicWrite",
    "atomic_write_bytes",
    "write_versioned_json",
    "read_versioned_json",
    "to_jsonable",
    "json_bytes",
    "read_yaml",
    "MAX_YAML_BYTES",
    "MAX_YAML_DEPTH",
    "names_a_path",
    "dataclass_from_dict",
    "FileRecord",
]


#: The largest configuration file :func:`read_yaml` parses [bytes]; the shipped ones are under 4 kB.
MAX_YAML_BYTES = 1 << 18
#: The deepest nesting of mappings and lists :func:`read_yaml` accepts; the shipped files nest 4 deep.
MAX_YAML_DEPTH = 32


def read_yaml(path: str | Path, *, what: str = "file") -> Any:
    """Parse a YAML configuration file, once, with bounded size and nesting.

    Args:
        path: The file.
        what: What it is, for the message (``"robot config file"``, ``"terrain config file"``...).

    Raises:
        ConfigError: The file is missing, unreadable, larger than :data:`MAX_YAML_BYTES`, not UTF-8,
            not valid YAML (the message quotes the offending line) or nested deeper than
            :data:`MAX_YAML_DEPTH`; the message names the file.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: {what} not found")
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:  # refused before reading: a configuration file is small
            raise ConfigError(
                f"{path}: {what} is {size:,} bytes; configuration files are limited to {MAX_YAML_BYTES:,} bytes"
            )
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: {what} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: {what} cannot be read: {exc.strerror or exc}") from None
    try:
        # libyaml's safe loader where PyYAML has it: ~10x faster, the same documents, and its
        # parser refuses nesting beyond 1000 levels itself
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(getattr(exc, "problem", "")):  # libyaml's own bound (1000)
            raise ConfigError(f"{path}: {what} is nested deeper than {MAX_YAML_DEPTH} levels") from None
        raise ConfigError(f"{path}: not valid YAML: {_yaml_problem(exc, text)}") from None
    except RecursionError:  # the pure-Python composer recurses per level
        raise ConfigError(f"{path}: {what} is nested deeper than {MAX_YAML_DEPTH} levels") from None
    if _depth(data) > MAX_YAML_DEPTH:
        raise ConfigError(f"{path}: {what} is nested deeper than {MAX_YAML_DEPTH} levels")
    return data


def _yaml_problem(exc: Exception, text: str) -> str:
    """A YAML error in one line, with the offending line quoted (libyaml's marks carry no snippet)."""
    parts = [getattr(exc, "context", None), getattr(exc, "problem", None)]
    message = "; ".join(p for p in parts if p) or " ".join(str(exc).split())
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    if mark is not None:
        lines = text.splitlines()
        quoted = lines[mark.line].strip()[:80] if mark.line < len(lines) else ""
        message += f" (line {mark.line + 1}, column {mark.column + 1}: {quoted!r})"
    return message


def _depth(data: Any) -> int:
    """The nesting depth of mappings and lists in ``data`` (0 for a scalar), without recursion."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, depth + 1)
            if deepest > MAX_YAML_DEPTH:
                return deepest
            stack.extend((child, depth + 1) for child in (node.values() if isinstance(node, dict) else node))
    return deepest


def names_a_path(value: str | os.PathLike) -> bool:
    """Whether a ``NAME|PATH`` argument (``--terrain``, ``--robot``, a suite) is a path: a ``Path``
    object, or text with a suffix (``.yaml``) or a path separator (``./flat``). Anything else names
    a shipped config, so a file or folder ``flat`` in the working directory never hides the shipped
    ``flat`` (write ``./flat`` for it)."""
    if not isinstance(value, str):
        return True
    return bool(Path(value).suffix) or os.sep in value or (os.altsep is not None and os.altsep in value)


def _umask() -> int:
    """The process umask (read and restored: os.umask has no read-only form)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class AtomicWrite:
    """The one way natmo writes a file: into a temporary file beside the target, renamed over it
    only once complete, so a reader never sees half a file and an interrupted write leaves none.

    For writers that want a file name (stable-baselines3's ``save``, imageio's video writer,
    matplotlib's ``savefig``, OMPL's database): ``with AtomicWrite(path) as tmp: writer(tmp)``
    commits when the block ends and discards the temporary file when it raises (an interrupt
    included); or call :meth:`commit` / :meth:`discard` where the writing spans several calls.
    The temporary file keeps the target's suffix (writers choose their format by it), and the
    committed file gets the user's normal permissions (``0o666`` less the umask, as ``open``
    gives), not the private ``0o600`` of a temporary file, so a shared cache or results folder
    stays readable to the others who may read it.

    Args:
        path: The target (its folder is created).

    Attributes:
        path: The target.
        tmp: The temporary file to write.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=f".tmp{self.path.suffix}", dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> Path:
        """Flush the written temporary file to disk, give it the normal permissions and rename it
        over the target; returns the target."""
        fd = os.open(self.tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(self.tmp, 0o666 & ~_umask())
        os.replace(self.tmp, self.path)
        return self.path

    def discard(self) -> None:
        """Remove the temporary file (nothing once committed)."""
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, with the user's normal permissions (:class:`AtomicWrite`)."""
    with AtomicWrite(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
    return Path(path)


def to_jsonable(obj: Any) -> Any:
    """numpy arrays and scalars -> lists and Python numbers, recursively; a non-finite float (NaN,
    inf: not in strict JSON) -> ``None`` (``null``), which :func:`dataclass_from_dict` reads back as NaN."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            return to_jsonable(obj.tolist())
        return obj.tolist()
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    return obj


def write_versioned_json(path: str | Path, *, fmt: str, version: int, robot_hash: str | None, body: dict) -> Path:
    """Write ``body`` under a versioned header, atomically."""
    doc = {"format": fmt, "version": version, "robot_hash": robot_hash, **body}
    return atomic_write_bytes(path, json_bytes(doc, separators=(",", ":")))


def json_bytes(obj: Any, **kwargs: Any) -> bytes:
    """``obj`` as strict JSON (UTF-8): :func:`to_jsonable` first (NaN -> null), then ``allow_nan=False``
    so that no bare ``NaN`` (which strict parsers refuse) can be written. Every JSON file natmo
    writes goes through here."""
    return json.dumps(to_jsonable(obj), allow_nan=False, **kwargs).encode()


def read_versioned_json(path: str | Path, *, fmt: str, version: int, robot_hash: str | None = None) -> dict:
    """Read a file written by :func:`write_versioned_json`, checking format, version and robot.

    Raises:
        LibraryError: Missing, not JSON (corrupt or truncated), another format, another version,
            or made for another robot model (``robot_hash`` given and different).
    """
    path = Path(path)
    if not path.is_file():
        raise LibraryError(f"{path}: file not found")
    try:
        doc = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LibraryError(f"{path}: corrupt or truncated ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise LibraryError(f"{path}: not a {fmt} file (format {got!r})")
    if doc.get("version") != version:
        raise LibraryError(f"{path}: {fmt} version {doc.get('version')!r}, this natmo reads version {version}")
    if robot_hash is not None and doc.get("robot_hash") != robot_hash:
        raise LibraryError(
            f"{path}: made for robot model {doc.get('robot_hash')!r}, not the loaded one ({robot_hash}); "
            "it is stale: rebuild it"
        )
    return doc


def dataclass_from_dict(cls, d: Any, what: str):
    """A dataclass (of defaulted fields) from a file's mapping: unknown keys refused, ``None`` read back
    as NaN for a float field (JSON has no NaN of its own).

    Raises:
        ValueError: Not a mapping, or a key ``cls`` has no field for (the message names ``what``).
    """
    if not isinstance(d, dict):
        raise ValueError(f"{what} must be a mapping, got {type(d).__name__}")
    unknown = sorted(set(d) - {f.name for f in fields(cls)})
    if unknown:
        raise ValueError(f"unknown {what} {unknown}")
    defaults = cls()
    return cls(**{k: (math.nan if v is None and isinstance(getattr(defaults, k), float) else v) for k, v in d.items()})


class FileRecord:
    """Mixin of the dataclasses natmo stores in its files (statistics): :meth:`to_dict` and a
    :meth:`from_dict` that refuses unknown keys; a subclass names itself in ``RECORD``."""

    RECORD: ClassVar[str] = "record"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Self:
        """From a file's mapping (an unknown key is refused: ValueError)."""
        return dataclass_from_dict(cls, d, cls.RECORD)
