"""The one route for files: inputs read only if regular and of a sane size, outputs atomic.

Every output trajik writes goes through :func:`atomic_open`: the data is written to a hidden
temporary file beside the target, flushed to disk, and renamed over the target only when
complete, so an interrupted or killed run never leaves a file cut mid-row that looks like a
result. A symlink at the target is refused (nothing is written through it to somewhere else).

A run directory carries a manifest, :data:`MANIFEST`, written last: the files trajik wrote there
with their sizes and SHA-256 hashes. ``overwrite`` (``--force``) replaces exactly those files
(:func:`claim_directory`); any other file is left alone, and one that a run would replace is
refused.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from trajik import validation
from trajik.exceptions import InvalidInput

__all__ = ["MANIFEST", "MAX_INPUT_BYTES", "add_to_manifest", "atomic_open", "check_parent",
           "check_target", "claim_directory", "make_directory", "read_bytes", "read_manifest",
           "read_text", "verify", "write_manifest"]

#: Largest input file (bytes) trajik reads: far above any scenario, URDF or sampled CSV.
MAX_INPUT_BYTES = 256 * 2**20

#: Name of the manifest a run directory carries (written last: its presence marks a complete
#: run).
MANIFEST = "trajik-manifest.json"


# -- reading ------------------------------------------------------------------------------------
def read_bytes(path: str | Path, name: str, *, max_bytes: int = MAX_INPUT_BYTES,
               error: type[InvalidInput] = InvalidInput) -> bytes:
    """The contents of ``path``, refused unless it is a regular file of at most ``max_bytes``.

    A FIFO, a device (``/dev/zero``) or a directory is refused before it is opened, so a read
    never blocks or runs without end.

    Raises
    ------
    InvalidInput
        (``error``) naming ``name`` and the path.
    """
    p = Path(path)
    try:
        info = p.stat()
    except FileNotFoundError:
        raise error(name, "file not found", got=str(p)) from None
    except OSError as exc:
        raise error(name, f"cannot be read ({exc.strerror or exc})", got=str(p)) from None
    if stat.S_ISDIR(info.st_mode):
        raise error(name, "is a directory, not a file", got=str(p))
    if not stat.S_ISREG(info.st_mode):
        raise error(name, "is not a regular file (a pipe, socket or device)", got=str(p),
                    expected="a file on disk")
    if info.st_size > max_bytes:
        raise error(name, f"is too large ({info.st_size / 2**20:.1f} MiB)", got=str(p),
                    expected=f"at most {max_bytes / 2**20:.0f} MiB")
    try:
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(name, f"cannot be read ({exc.strerror or exc})", got=str(p)) from None
    if len(data) > max_bytes:  # grew while being read
        raise error(name, "is too large", got=str(p), expected=f"at most {max_bytes} bytes")
    return data


def read_text(path: str | Path, name: str, *, max_bytes: int = MAX_INPUT_BYTES,
              error: type[InvalidInput] = InvalidInput) -> str:
    """:func:`read_bytes` decoded as UTF-8; a leading byte-order mark is dropped.

    Newlines are kept as they are (CRLF too), as :func:`open` with ``newline=""`` does.
    """
    data = read_bytes(path, name, max_bytes=max_bytes, error=error)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(name, f"is not UTF-8 text (byte {exc.start} cannot be decoded)",
                    got=str(path), expected="a UTF-8 (or ASCII) text file") from None


def files_named(pattern: str, suffixes: tuple[str, ...]) -> list[Path]:
    """The files a command-line argument names, sorted.

    A directory's files with one of ``suffixes`` (any case), else those a glob matches
    (``pattern`` itself when it names a file).

    >>> files_named("no-such-dir/*.toml", (".toml",))
    []
    """
    import glob

    base = Path(pattern)
    if base.is_dir():
        return sorted(p for p in base.iterdir() if p.is_file() and p.suffix.lower() in suffixes)
    return sorted(Path(p) for p in glob.glob(pattern) if Path(p).is_file())


# -- writing ------------------------------------------------------------------------------------
def check_target(path: str | Path, overwrite: bool, name: str = "path", *,
                 parent_exists: bool = False) -> Path:
    """``path`` as a Path if :func:`atomic_open` may write it (see there), else the error.

    With ``parent_exists``, its directory must exist too (see :func:`check_parent`).
    """
    overwrite = validation.flag(overwrite, "overwrite")  # "no" is truthy: never a yes
    p = Path(path)
    if p.is_symlink():
        raise InvalidInput(name, "is a symbolic link; trajik does not write through links",
                           got=str(p), expected="a plain path (remove the link)")
    if p.is_dir():
        raise InvalidInput(name, "is a directory", got=str(p), expected="a file path")
    if p.exists() and not overwrite:
        raise InvalidInput(name, "exists and would be overwritten", got=str(p),
                           expected="a new path, or overwrite=True (--force on the CLI)")
    check_parent(p, name, exists=parent_exists)
    return p


def check_parent(path: Path, name: str, *, exists: bool = False) -> None:
    """Refuse ``path`` below a file (an OSError later) and, with ``exists``, in no directory."""
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidInput(name, f"is below {parent}, which is a file", got=str(path),
                                   expected="a path in a directory")
            break
    if exists and not path.parent.is_dir():
        raise InvalidInput(name, "is in a directory that does not exist", got=str(path),
                           expected="a path in an existing directory")


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", *, overwrite: bool = False,
                name: str = "path", newline: str | None = None) -> Iterator[IO[Any]]:
    """Open a hidden temporary file beside ``path``; rename it over ``path`` when the block ends.

    Parameters
    ----------
    path : str or Path
        The target. A symlink or a directory there is refused; an existing file needs
        ``overwrite``.
    mode : {"w", "wb"}
    overwrite : bool
    name : str
        The parameter named in errors.
    newline : str, optional
        As for :func:`open` (text mode).

    Raises
    ------
    InvalidInput
        For a refused target, or an OS error while writing (the target is then untouched).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_open(d / "a.txt") as fh:
    ...     _ = fh.write("done")
    >>> (d / "a.txt").read_text(), sorted(p.name for p in d.iterdir())
    ('done', ['a.txt'])
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes only, mode 'w' or 'wb', not {mode!r}")
    p = check_target(path, overwrite, name, parent_exists=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".part")
    except OSError as exc:
        raise InvalidInput(name, f"cannot be written ({exc.strerror or exc})",
                           got=str(p)) from None
    try:
        fh: IO[Any] = (os.fdopen(fd, "wb") if mode == "wb" else
                       os.fdopen(fd, "w", encoding="utf-8", newline=newline))
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        if Path(p).is_symlink():  # appeared while writing: still never written through
            raise InvalidInput(name, "became a symbolic link while being written", got=str(p))
        os.replace(tmp, p)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise InvalidInput(name, f"cannot be written ({exc.strerror or exc})",
                               got=str(p)) from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# -- the manifest of a run directory ------------------------------------------------------------
def _digest(path: Path) -> dict[str, Any]:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}


def read_manifest(directory: str | Path) -> dict[str, dict[str, Any]] | None:
    """The files the manifest of ``directory`` lists (name -> size, hash), or None without one.

    Raises
    ------
    InvalidInput
        Naming the manifest when it exists but is damaged.
    """
    p = Path(directory) / MANIFEST
    if not p.exists() and not p.is_symlink():
        return None
    text = read_text(p, MANIFEST, max_bytes=2**20)
    try:
        doc = json.loads(text)
        files = doc["files"]
        if not isinstance(files, dict) or not all(
                isinstance(k, str) and isinstance(v, dict) for k, v in files.items()):
            raise TypeError
    except (ValueError, KeyError, TypeError):
        raise InvalidInput(MANIFEST, "is damaged (not the JSON trajik writes)",
                           got=str(p)) from None
    # a name with a separator would point outside the directory: never ours
    return {k: v for k, v in files.items() if k == Path(k).name and k not in ("", ".", "..")}


def write_manifest(directory: str | Path, files: Iterable[Path],
                   extra: dict[str, Any] | None = None) -> Path:
    """Write the manifest of ``directory`` listing ``files`` (which must lie directly in it)."""
    d = Path(directory)
    listed: dict[str, dict[str, Any]] = {}
    for f in files:
        f = Path(f)
        if f.parent.resolve() != d.resolve():
            raise ValueError(f"{f} is not in {d}")
        listed[f.name] = _digest(f)
    doc = {**(extra or {}), "files": dict(sorted(listed.items()))}
    target = d / MANIFEST
    with atomic_open(target, overwrite=True, name=str(target)) as fh:
        fh.write(json.dumps(doc, indent=2) + "\n")
    return target


def add_to_manifest(directory: str | Path, files: Iterable[Path]) -> Path:
    """Add (or refresh) ``files`` in the manifest of ``directory``, keeping its other entries.

    Entries whose file is gone or no longer a regular file are dropped.
    """
    d = Path(directory)
    p = d / MANIFEST
    doc: dict[str, Any] = {}
    if p.is_file() and not p.is_symlink():
        with contextlib.suppress(ValueError):
            loaded = json.loads(read_text(p, MANIFEST, max_bytes=2**20))
            doc = loaded if isinstance(loaded, dict) else {}
    listed = read_manifest(d) if doc else {}
    keep = [d / n for n in (listed or {}) if (d / n).is_file() and not (d / n).is_symlink()]
    new = {Path(f).name for f in files}
    extra = {k: v for k, v in doc.items() if k != "files"}
    return write_manifest(d, [*(f for f in keep if f.name not in new), *map(Path, files)],
                          extra=extra)


def verify(directory: str | Path, name: str, field: str = "DIR") -> Path:
    """``directory/name`` after checking it is the file the manifest lists (size and hash).

    Raises
    ------
    InvalidInput
        Naming ``field`` when the directory has no manifest, the manifest does not list the
        file, or the file changed since trajik wrote it.
    """
    d = Path(directory)
    listed = read_manifest(d)
    if listed is None:
        raise InvalidInput(field, f"has no {MANIFEST}: the run is incomplete (interrupted) or "
                           "was not written by trajik", got=str(d),
                           expected="a directory written by 'trajik run'")
    if name not in listed:
        raise InvalidInput(field, f"the run did not write {name}", got=str(d))
    p = d / name
    if p.is_symlink() or not p.is_file() or _digest(p) != {
            "bytes": listed[name].get("bytes"), "sha256": listed[name].get("sha256")}:
        raise InvalidInput(field, f"{name} was changed or damaged since trajik wrote it",
                           got=str(p), expected="the run's own file (run it again)")
    return p


def make_directory(directory: str | Path, field: str,
                   error: type[InvalidInput] = InvalidInput) -> list[Path]:
    """Create ``directory`` and its missing parents; return those created, deepest last.

    An existing directory is left as it is. A failure names ``field`` (``error``), with the
    system's reason.

    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> [p.relative_to(d).as_posix() for p in make_directory(d / "a" / "b", "out")]
    ['a', 'a/b']
    >>> make_directory(d / "a", "out")
    []
    """
    d = Path(directory)
    missing = [p for p in (d, *d.parents) if not p.exists()][::-1]
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise error(field, f"cannot be created ({exc.strerror or exc})", got=str(d)) from None
    return missing


def claim_directory(directory: str | Path, names: Iterable[str], *, overwrite: bool,
                    field: str, clear: bool = True,
                    error: type[InvalidInput] = InvalidInput) -> None:
    """Make ``directory`` ready for a run that writes ``names``; nothing foreign is touched.

    A missing directory is created (with ``clear``). An existing one must be a directory; when
    it is not empty it needs ``overwrite``, and a file among ``names`` that its manifest does
    not list is refused (trajik did not write it). With ``clear`` the files the manifest lists
    are then removed, the manifest first, so that a run interrupted from there on is never
    taken for a complete one, and no file of the earlier run is left beside the new ones.

    Parameters
    ----------
    directory : str or Path
    names : iterable of str
        The file names the run will write there.
    overwrite : bool
        ``--force``.
    field : str
        The setting named in errors (``output.directory``, ``--out``).
    clear : bool
        False: only check (nothing is created or removed).
    error : type of InvalidInput

    Raises
    ------
    InvalidInput
        (``error``) naming ``field``; nothing has been removed then.
    """
    overwrite = validation.flag(overwrite, "overwrite", error=error)
    d = Path(directory)
    for parent in (d, *d.parents):
        if parent.exists() and not parent.is_dir():
            what = "is a file" if parent == d else f"is below {parent}, a file"
            raise error(field, f"{what}, not a directory", got=str(d),
                        expected="a directory path")
    if not d.exists():
        if clear:
            make_directory(d, field, error=error)
        return
    try:
        present = {p.name for p in d.iterdir()}
    except OSError as exc:
        raise error(field, f"cannot be listed ({exc.strerror or exc})", got=str(d)) from None
    if not present:
        return
    if not overwrite:
        raise error(field, "exists and is not empty; nothing was overwritten", got=str(d),
                    expected="a new directory, or --force to replace the files trajik "
                    "wrote there")
    try:
        owned = read_manifest(d) or {}
    except InvalidInput as exc:
        raise error(field, f"{exc.field}: {exc.problem}", got=str(d)) from None
    foreign = sorted(n for n in names if n in present and n not in owned and n != MANIFEST)
    if foreign:
        raise error(field, f"holds {', '.join(foreign)}, which trajik did not write (not in "
                    f"its {MANIFEST}); nothing was overwritten", got=str(d),
                    expected="a directory of an earlier trajik run, or a new one")
    if clear:
        for n in [MANIFEST, *owned]:
            p = d / n
            # a link put in place of a file trajik wrote is removed itself, never followed (its
            # target stays); a directory put there is left alone
            if p.is_symlink() or p.is_file():
                p.unlink()
