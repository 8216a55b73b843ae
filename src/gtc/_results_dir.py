"""Results folders: gtc only ever replaces what gtc wrote.

Every folder gtc writes (Result.save, gtc simulate, gtc reproduce) carries a
manifest, gtc-manifest.json, that lists its own files (relative name and kind,
"file" or "dir") with the gtc version and the kind of folder ("result",
"report", ...). Writing a results folder at DIR:

- DIR does not exist, or is an empty folder: it is created.
- DIR is a gtc results folder of the same kind (a manifest, and nothing in it
  that the manifest does not list): it is replaced whole, all files together.
  A gtc folder of another kind (e.g. a sweep's, given to Result.save) is
  refused: it is not replaced by a different kind of output.
- anything else is refused with ResultsDirError, naming DIR and the first
  files gtc did not write. gtc never deletes, moves or overwrites them. (The
  choice: refuse, rather than write beside them into a new subfolder, because
  results that silently land elsewhere surprise as much as lost files; a
  folder written by a gtc without manifests is refused too: remove it by hand.)
- DIR is not the working directory, nor a folder that contains it, and not a
  path under a file; its parent must be writable.

`check_writable` checks all of this before any computation (the CLI and
`reproduce` call it first), so that a run is never lost to a bad target.

The new folder is built in a staging folder beside DIR (.DIR.gtc-partial-XXXX,
same file system) and swapped in with one rename: on Linux renameat2 with
RENAME_EXCHANGE, so a look-up of DIR finds the old complete folder or the new
complete one, never a mix and never nothing (a reader that opened the old
folder just before the swap sees it emptied as it is removed); elsewhere two
renames, with a moment in which DIR is absent. Writers of the same DIR take a lock on its parent folder
for the swap, so concurrent writers succeed one after the other and the last
one's folder stays, complete. A run that fails before the swap leaves DIR as
it was and removes its staging folder (a process killed while writing leaves
its .DIR.gtc-partial-XXXX behind, safe to remove).

Folders filled part by part (gtc sweep --out): `open_parts_folder` creates or
reopens one with the same refusals, before any work. Its manifest also lists
the name patterns of the parts gtc streams into it (results/part-*.parquet)
and an identity (what the parts were computed from): a new run needs a new
or empty folder (or one holding only its manifest); `resume=True` accepts only
a gtc folder of the same kind and identity. Files written into such a folder
later (a table, the plots) go through `write_into`: each is written beside its
name and renamed over it (atomic), only if it is absent or listed in the
manifest, and is then listed. Temporary files of these writes
(.NAME.gtc-partial-XXXXXXXX) count as gtc's own, so a killed run does not
lock its folder.

Single files (a replay page, and the files of the next tools: an identified
URDF, an excitation scenario) go through `write_file`; `check_file_writable` is
its preflight. gtc knows a file is its own by a marker line that it writes
into each of them near the top, `file_marker(kind)`: "gtc-file: KIND (...)",
in the format's own comment (<!-- --> in HTML and XML, # in TOML), within the
first MARKER_BYTES bytes. A path is written when:

- it does not exist: it is created (and the folders above it);
- it is a regular file carrying the marker of the same kind: it is replaced
  atomically (written beside it, then one rename);
- anything else is refused with ResultsDirError naming the option: a file
  without the marker (a user's, or another gtc output such as results.npz,
  which carries no marker), a file of another kind, a folder, a symbolic link,
  a path below a file, or a place gtc cannot write. A folder is never a file
  target.

A file written into a gtc results folder (one with a manifest, e.g. the replay
page of `gtc replay RUN`) is listed in its manifest, so that the folder stays
gtc's and is replaced whole later.

The ResultsDirError messages are one line each and start with the name of the
option or argument given (`name`).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fnmatch
import json
import os
import re
import secrets
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Iterator, Optional

MANIFEST = "gtc-manifest.json"
FORMAT = "gtc-results-folder"
_SHOWN = 5  # foreign files named in an error
MARKER = "gtc-file"
MARKER_BYTES = 4096  # the marker is looked for in this many bytes at the start of a file
# the temporary file of an atomic write, beside its target: .NAME.gtc-partial-XXXXXXXX
_TEMP = re.compile(r"(^|.*/)\.[^/]+\.gtc-partial-[0-9a-f]{8}$")


class ResultsDirError(ValueError):
    """A results folder gtc will not write (it holds files gtc did not write,
    is the working directory, is a file, or is not writable)."""


def _version() -> str:
    from ._version import __version__

    return __version__


# the manifest --------------------------------------------------------------------


def read_manifest(directory) -> Optional[dict]:
    """The manifest of a gtc results folder, or None if there is none (or it is not gtc's)."""
    try:
        data = json.loads((Path(directory) / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("files"), list):
        return None
    return data


def _entries(directory: Path) -> dict:
    """Every entry under `directory` (relative posix name -> "file", "dir" or "other"), in walk order."""
    out = {}
    for root, dirs, files in os.walk(directory):
        rel = Path(root).relative_to(directory)
        for d in sorted(dirs):
            p = Path(root) / d
            out[(rel / d).as_posix()] = "other" if p.is_symlink() else "dir"
        for f in sorted(files):
            p = Path(root) / f
            out[(rel / f).as_posix()] = "file" if p.is_file() and not p.is_symlink() else "other"
        dirs[:] = [d for d in sorted(dirs) if not (Path(root) / d).is_symlink()]
    return out


def write_manifest(directory, kind: str) -> Path:
    """List every file and folder in `directory` (recursively) in its manifest."""
    directory = Path(directory)
    files = [{"name": name, "kind": k} for name, k in _entries(directory).items()
             if name != MANIFEST and k in ("file", "dir")]  # gtc writes no links
    data = {"format": FORMAT, "kind": kind, "gtc_version": _version(), "files": files}
    old = read_manifest(directory)
    for key in ("patterns", "identity"):  # a parts folder's own entries stay
        if old is not None and key in old:
            data[key] = old[key]
    return _write_manifest_data(directory, data)


def _write_manifest_data(directory: Path, data: dict) -> Path:
    """The manifest, replaced atomically (a reader finds the old one or the new one)."""
    path = Path(directory) / MANIFEST
    _replace_bytes(path, (json.dumps(data, indent=1) + "\n").encode())
    return path


def _replace_bytes(path: Path, data: bytes) -> None:
    """Write `data` to a temporary file beside `path`, then rename it over `path`."""
    tmp = path.parent / f".{path.name}.gtc-partial-{secrets.token_hex(4)}"
    try:
        with open(tmp, "xb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def register(directory, *names: str) -> Path:
    """Add files written later into an existing gtc results folder (e.g. a
    replay page) to its manifest; ResultsDirError if it is not gtc's."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    if manifest is None:
        raise ResultsDirError(f"directory: '{directory}' is not a gtc results folder (no {MANIFEST})")
    listed = {f.get("name") for f in manifest["files"] if isinstance(f, dict)}
    entries = _entries(directory)
    for name in names:
        if entries.get(name) not in ("file", "dir"):
            raise ResultsDirError(f"names: expected files in '{directory}', got {name!r}")
        if name not in listed:
            manifest["files"].append({"name": name, "kind": entries[name]})
    return _write_manifest_data(directory, manifest)


def foreign_files(directory) -> list:
    """Entries of `directory` (relative names) that its manifest does not list:
    every entry if it has no manifest; [] for an empty or missing folder."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    entries = _entries(directory)
    manifest = read_manifest(directory)
    own = {} if manifest is None else {f.get("name"): f.get("kind") for f in manifest["files"] if isinstance(f, dict)}
    if manifest is None:
        return list(entries)
    own[MANIFEST] = "file"
    patterns = [p for p in manifest.get("patterns", ()) if isinstance(p, str)]

    def mine(name, k):
        if own.get(name) == k:
            return True
        return k == "file" and (bool(_TEMP.match(name)) or any(fnmatch.fnmatchcase(name, p) for p in patterns))

    return [name for name, k in entries.items() if not mine(name, k)]


def _refusal(name: str, target: Path, foreign: list) -> ResultsDirError:
    shown = ", ".join(foreign[:_SHOWN]) + (f" and {len(foreign) - _SHOWN} more" if len(foreign) > _SHOWN else "")
    return ResultsDirError(
        f"{name}: '{target}' holds files gtc did not write ({shown}); gtc replaces only its own results "
        "folders: give a new or empty folder, or move those files away"
    )


# the preflight -------------------------------------------------------------------


def check_writable(directory, name: str = "out", kind: Optional[str] = None) -> Path:
    """Refuse (ResultsDirError, one line naming `name` and the folder) a results
    folder that gtc could not write or would have to delete a user's file for
    (see the module docstring), or with `kind` a gtc folder of another kind;
    return its absolute path. Creates nothing."""
    target = _folder_target(directory, name)
    if target.is_dir():
        foreign = foreign_files(target)
        if foreign:
            raise _refusal(name, target, foreign)
        manifest = read_manifest(target)
        if kind is not None and manifest is not None and manifest.get("kind") != kind:
            raise ResultsDirError(f"{name}: '{target}' is a gtc {manifest.get('kind')} folder, not a {kind} folder: gtc "
                                  "replaces a folder only with one of its kind; give a new or empty folder")
        if not os.access(target, os.W_OK | os.X_OK):
            raise ResultsDirError(f"{name}: '{target}' is not writable")
    _check_parent(target, name)
    return target


def _absolute(path, name: str, what: str) -> Path:
    """The absolute path (its last part not resolved: a link stays a link)."""
    try:
        target = Path(os.path.abspath(os.fspath(path)))
        return target.parent.resolve() / target.name if target.name else target.resolve()
    except (TypeError, OSError, RuntimeError) as e:
        raise ResultsDirError(f"{name}: expected a {what} path, got {path!r} ({e})") from None


def _folder_target(directory, name: str) -> Path:
    """The folder's absolute path; refused: the working directory or a folder above
    it, a symbolic link, a file."""
    target = _absolute(directory, name, "folder")
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        what = "the working directory" if target == cwd else f"a folder that contains the working directory {cwd}"
        raise ResultsDirError(f"{name}: expected a results folder of its own, got '{directory}', which is {what}; "
                              "give a new or empty folder, e.g. out/run1")
    if target.is_symlink():
        raise ResultsDirError(f"{name}: '{target}' is a symbolic link: give the folder it points to, or a new one")
    if target.exists() and not target.is_dir():
        raise ResultsDirError(f"{name}: '{target}' is a file, not a folder")
    return target


def _check_parent(target: Path, name: str) -> Path:
    """The nearest existing folder above `target` (created into later): refused if
    it is a file or gtc cannot create an entry in it. Creates nothing that stays."""
    base = target.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise ResultsDirError(f"{name}: '{target}' is below '{base}', which is a file, not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".gtc-probe-", dir=base))
    except OSError as e:
        raise ResultsDirError(f"{name}: cannot write '{target}': '{base}' is not writable ({e.strerror})") from None
    return base


# folders filled part by part (gtc sweep) --------------------------------------------


def check_parts_folder(directory, kind: str, *, resume: bool = False, identity=None, name: str = "out",
                       resume_name: str = "resume", what: str = "results") -> Path:
    """The preflight of `open_parts_folder` (same arguments); creates nothing."""
    target = _folder_target(directory, name)
    if not target.is_dir():
        if resume:
            raise ResultsDirError(f"{resume_name}: expected a gtc {kind} folder to continue, got '{target}', which does "
                                  f"not exist; run without {resume_name} to start one there")
        _check_parent(target, name)
        return target
    foreign = foreign_files(target)
    if foreign:
        raise _refusal(name, target, foreign)
    manifest = read_manifest(target)
    entries = [e for e in _entries(target) if e != MANIFEST]
    if manifest is None:  # an empty folder (no manifest: anything else is foreign)
        if resume:
            raise ResultsDirError(f"{resume_name}: expected a gtc {kind} folder to continue, got '{target}', an empty "
                                  f"folder; run without {resume_name} to start one there")
    elif manifest.get("kind") != kind:
        raise ResultsDirError(f"{name}: '{target}' is a gtc {manifest.get('kind')} folder, not a {kind} folder: "
                              "give a new or empty folder")
    elif resume and identity is not None and manifest.get("identity") != identity:
        raise ResultsDirError(f"{resume_name}: '{target}' holds the {what} of another {kind} "
                              f"({_identity_text(manifest.get('identity'))}; this one: {_identity_text(identity)}); "
                              f"give a new or empty folder, or this {kind}'s own")
    elif not resume and entries:
        raise ResultsDirError(f"{name}: '{target}' already holds the {what} of a {kind}; use {resume_name} to continue it, "
                              "or give a new or empty folder")
    if not os.access(target, os.W_OK | os.X_OK):
        raise ResultsDirError(f"{name}: '{target}' is not writable")
    return target


def _identity_text(identity) -> str:
    if not isinstance(identity, dict):
        return "no identity recorded"
    return ", ".join(f"{k} {v}" for k, v in identity.items())


def open_parts_folder(directory, kind: str, *, patterns=(), resume: bool = False, identity=None, name: str = "out",
                      resume_name: str = "resume", what: str = "results") -> Path:
    """Create (or, with resume=True, reopen) a folder that gtc fills part by part
    (module docstring); `patterns`: the names (fnmatch, relative) of the parts it
    streams in; `identity`: a JSON-able value that a resumed folder must match.
    Returns its absolute path."""
    target = check_parts_folder(directory, kind, resume=resume, identity=identity, name=name,
                                resume_name=resume_name, what=what)
    target.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(target)
    if manifest is None:
        manifest = {"format": FORMAT, "kind": kind, "gtc_version": _version(), "files": []}
    manifest.update(patterns=sorted(set(manifest.get("patterns", [])) | set(patterns)), identity=identity)
    _write_manifest_data(target, manifest)
    return target


def write_into(directory, relname: str, data: bytes, *, name: str = "out") -> Path:
    """Write one file (`relname`, relative) into the gtc folder `directory`:
    refused (ResultsDirError) unless it is absent or listed in the manifest;
    replaced atomically, then listed. Returns its path."""
    directory = Path(directory)
    path = directory / relname
    with _locked(directory):
        manifest = read_manifest(directory)
        if manifest is None:
            raise ResultsDirError(f"{name}: '{directory}' is not a gtc results folder (no {MANIFEST})")
        listed = {f.get("name"): f.get("kind") for f in manifest["files"] if isinstance(f, dict)}
        if os.path.lexists(path) and (listed.get(relname) != "file" or path.is_symlink() or not path.is_file()):
            raise _refusal(name, directory, [relname])
        path.parent.mkdir(parents=True, exist_ok=True)
        _replace_bytes(path, data)
        if relname not in listed:
            manifest["files"].append({"name": relname, "kind": "file"})
            _write_manifest_data(directory, manifest)
    return path


def remove_own(directory, relname: str) -> bool:
    """Remove one of gtc's files from the gtc folder `directory` (e.g. a plot a
    later run no longer makes) and unlist it: only a regular file its manifest
    lists; anything else is left alone. True if it was removed."""
    directory = Path(directory)
    path = directory / relname
    with _locked(directory):
        manifest = read_manifest(directory)
        if manifest is None:
            return False
        listed = [f for f in manifest["files"] if isinstance(f, dict) and f.get("name") == relname]
        if not listed or listed[0].get("kind") != "file" or path.is_symlink() or not path.is_file():
            return False
        path.unlink()
        manifest["files"] = [f for f in manifest["files"] if f not in listed]
        _write_manifest_data(directory, manifest)
    return True


# single files ------------------------------------------------------------------------


def file_marker(kind: str) -> str:
    """The marker line gtc writes near the top of each of its single files
    (in the format's comment syntax): how gtc knows later that it may replace it."""
    if not re.fullmatch(r"[a-z][a-z0-9-]*", kind):
        raise ValueError(f"kind: expected a lowercase word, got {kind!r}")
    return (f"{MARKER}: {kind} (written by gtc {_version()}; gtc replaces this file only while this line is in it)")


_MARKER_RE = re.compile(rb"gtc-file: ([a-z][a-z0-9-]*) \(written by gtc ")


def file_kind(path) -> Optional[str]:
    """The kind in a gtc file's marker, or None for a file without one (or unreadable)."""
    try:
        with open(path, "rb") as f:
            head = f.read(MARKER_BYTES)
    except OSError:
        return None
    m = _MARKER_RE.search(head)
    return m.group(1).decode() if m else None


def check_file_writable(path, kind: str, name: str = "path") -> Path:
    """Refuse (ResultsDirError, one line naming `name`) a single-file target that
    gtc must not write (module docstring); return its absolute path. Creates nothing."""
    target = _absolute(path, name, "file")
    if os.fspath(path) in ("", ".") or target.is_dir() and not target.is_symlink():
        what = "the working directory" if target == Path.cwd().resolve() else "a folder"
        raise ResultsDirError(f"{name}: expected a file, got '{path}', which is {what}; give a file name, e.g. "
                              f"{Path(path) / ('replay.html' if kind == 'replay' else 'out.' + kind)}")
    if target.is_symlink():
        raise ResultsDirError(f"{name}: '{target}' is a symbolic link: give the file it points to, or a new one")
    if os.path.lexists(target):
        if not target.is_file():
            raise ResultsDirError(f"{name}: '{target}' is not a regular file")
        found = file_kind(target)
        if found is None:
            raise ResultsDirError(f"{name}: '{target}' is a file gtc did not write (no '{MARKER}' marker); gtc replaces only "
                                  "its own files: give a new name, or move that file away")
        if found != kind:
            raise ResultsDirError(f"{name}: '{target}' is a gtc {found} file, not a {kind} file: give another name")
        if not os.access(target.parent, os.W_OK | os.X_OK):
            raise ResultsDirError(f"{name}: cannot write '{target}': '{target.parent}' is not writable")
        return target
    _check_parent(target, name)
    return target


def write_file(path, data, kind: str, name: str = "path") -> Path:
    """Write one of gtc's single files (module docstring): `data` (str, written
    as UTF-8, or bytes) must carry file_marker(kind) in its first MARKER_BYTES
    bytes; refused (ResultsDirError) as check_file_writable refuses; replaced
    atomically; listed in the manifest when its folder is a gtc results folder.
    Returns the path."""
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    m = _MARKER_RE.search(raw[:MARKER_BYTES])
    if m is None or m.group(1).decode() != kind:
        raise ValueError(f"data: expected the marker file_marker({kind!r}) in its first {MARKER_BYTES} bytes")
    target = check_file_writable(path, kind, name)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with _locked(target.parent):
            target = check_file_writable(target, kind, name)  # again: a file may have appeared meanwhile
            _replace_bytes(target, raw)
            if read_manifest(target.parent) is not None:
                register(target.parent, target.name)
    except OSError as e:
        raise ResultsDirError(f"{name}: cannot write '{target}': {e.strerror or e}") from None
    return Path(path)


# the swap --------------------------------------------------------------------------


def _new_folder(parent: Path, prefix: str) -> Path:
    """A new, uniquely named folder with the permissions of the umask (mkdtemp's are 0700)."""
    while True:
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue



def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders atomically (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):  # file system without exchange
        return False
    raise OSError(err, os.strerror(err), str(b))


@contextlib.contextmanager
def _locked(folder: Path):
    """An exclusive lock on a folder (flock on its descriptor), where available."""
    try:
        import fcntl
    except ImportError:  # Windows: no lock
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _swap(staging: Path, target: Path, name: str, kind: Optional[str] = None):
    """Put `staging` at `target`, replacing an older gtc folder there (module docstring)."""
    with _locked(target.parent):
        if not os.path.lexists(target):
            os.rename(staging, target)
            return
        foreign = foreign_files(target) if target.is_dir() else [target.name]
        if foreign:
            raise _refusal(name, target, foreign)
        check_writable(target, name, kind)  # e.g. a sweep folder made there meanwhile
        if _exchange(staging, target):
            # staging now holds the old folder; a file a user added a moment ago sends it back
            late = foreign_files(staging)
            if late:
                _exchange(staging, target)
                raise _refusal(name, target, late)
            shutil.rmtree(staging)
            return
        old = _new_folder(target.parent, f".{target.name}.gtc-old-")
        os.replace(target, old / target.name)
        os.rename(staging, target)
        shutil.rmtree(old)


@contextlib.contextmanager
def writing(directory, kind: str, name: str = "out") -> Iterator[Path]:
    """Write a results folder: yields an empty staging folder to fill; on a
    normal exit its manifest is written and it replaces `directory` in one
    swap; on an exception it is removed and `directory` stays as it was.

        with writing("out/run1", "result") as tmp:
            (tmp / "metrics.json").write_text(...)

    Raises ResultsDirError (before yielding) for a target gtc must not write.
    If the folder gained foreign files while the run was being written, the
    swap is refused and the new results stay in the staging folder (named in
    the error)."""
    target = check_writable(directory, name, kind)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = _new_folder(target.parent, f".{target.name}.gtc-partial-")
    keep = False
    try:
        yield staging
        write_manifest(staging, kind)
        try:
            _swap(staging, target, name, kind)
        except ResultsDirError as e:
            keep = True
            raise ResultsDirError(f"{e}; the new results are in '{staging}'") from None
    except BaseException:
        if not keep:
            shutil.rmtree(staging, ignore_errors=True)
        raise
