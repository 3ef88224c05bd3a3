"""The files xphd writes and locks: lock files, and outputs written whole, as one set, and
never over a file xphd did not write.

Lock files
    :class:`ExclusiveLock` opens its file without following a link, never truncates it,
    refuses a file that is not an xphd lock (a user's own ``.xphd.lock``), and never
    removes it: a lock file removed while held lets a second process create and lock a
    new file at the same name while the first still holds the old one.

Ownership
    Every folder xphd writes outputs into holds a manifest, ``.xphd-files.json``, naming
    each file xphd wrote there with the sha256 of its content.  A file is xphd's, and may
    be replaced, when the manifest names it with its current content; a file the manifest
    does not name is xphd's when it, or a file of its set beside it, carries xphd's mark
    (``"xphd_version"`` in a record, the figures' PNG text key, the netCDF attributes):
    results of the versions before the manifest.  Anything else, a link, a folder or a
    file changed since xphd wrote it is refused in one line naming it
    (:class:`ForeignFileError`).

Output sets
    A command's files form one set (``pareto.csv``, ``pareto.png``, ``pareto.json``):
    inside :func:`output_set`, :func:`replaced_atomically` stages each file as a
    temporary beside its target (created exclusively, without following links) and the
    set is committed at the end: the temporaries are synced, the manifest is written with
    their hashes and a ``pending`` entry naming them (the commit point), then they are
    renamed into place and the manifest is rewritten without ``pending``.  A kill before
    the commit point leaves the old set (the temporaries are removed by the next
    writer); a kill after it is completed by the next writer or reader
    (:func:`settle_outputs`): either way the folder holds the old set or the new one.
    Outside a set, one file is a set of its own.
"""
import contextlib
import errno
import fcntl
import hashlib
import json
import math
import os
import re
import secrets
import stat
import time
from pathlib import Path

from .errors import StorageError

__all__ = ["ExclusiveLock", "ForeignFileError", "MANIFEST", "output_set",
           "replaced_atomically", "write_text_atomic", "refuse_foreign", "settle_outputs",
           "is_xphd_file", "create_file", "remove_idle_lock", "record_written",
           "SharedLock", "wait_unshared", "read_pending"]

#: The manifest of the files xphd wrote in a folder (their sha256 and their set).
MANIFEST = ".xphd-files.json"
#: The lock serialising the commits of output sets in one folder (held for milliseconds).
_COMMIT_LOCK = ".xphd-files.lock"
#: The first line of every lock file xphd creates.
_LOCK_MARK = b"xphd lock file (kept: a lock file is never removed while held)\n"
#: Byte strings that only files written by xphd carry (records, figures, datasets,
#: the recommendation's text): files written before the manifest existed.
_MARKS = (b"xphd_version", b"xphd-bottomed-out", b"xphd_sweep", b"# Recommendation for study `")
_MARK_BYTES = 1 << 16  # marks sit in the first bytes (JSON keys near the top, PNG text)
#: A staged temporary: ``.<target>.xphd-<pid>-<token>.tmp``.
_STAGED = re.compile(r"^\.(?P<target>.+)\.xphd-(?P<pid>\d+)-[0-9a-f]+\.tmp$")
_NOFOLLOW = os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


class ForeignFileError(StorageError):
    """A file xphd would write or lock that is not xphd's; str() names it and the rule."""


def _foreign(path, what):
    return ForeignFileError(f"{path}: {what} (xphd never replaces, follows or locks a file "
                            "it did not write); move it away or pick another --out")


# --- lock files -------------------------------------------------------------------------

class ExclusiveLock:
    """An exclusive lock on ``path`` for the length of a ``with`` block (fcntl.flock).

    ``refusal()`` gives the exception raised when another process holds it; with
    ``wait`` the lock is waited for instead.  The file is created without following a
    link and never truncated nor removed (see the module's docstring); a file there that
    is not an xphd lock file is refused (:class:`ForeignFileError`)."""

    _mode = fcntl.LOCK_EX

    def __init__(self, path, refusal, wait=False):
        self.path = Path(path)
        self.refusal = refusal
        self.wait = wait
        self.fd = None

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:  # O_NONBLOCK: a FIFO at the name is not waited on
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | _NOFOLLOW, 0o666)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise _foreign(self.path, "a symbolic link where xphd's lock file "
                                          "belongs") from None
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise _foreign(self.path, "not a regular file where xphd's lock file belongs")
            head = os.pread(fd, len(_LOCK_MARK), 0)
            if head and head != _LOCK_MARK:  # empty: a lock of xphd 0.1, or just created
                raise _foreign(self.path, "a file of yours where xphd's lock file belongs")
            try:
                fcntl.flock(fd, self._mode | (0 if self.wait else fcntl.LOCK_NB))
            except BlockingIOError:
                raise self.refusal() from None
            if not head:
                os.pwrite(fd, _LOCK_MARK, 0)
        except BaseException:
            os.close(fd)
            raise
        self.fd = fd
        return self

    def __exit__(self, *exc):
        # closing releases the lock; the file stays (removing a held lock is the bug)
        os.close(self.fd)
        self.fd = None


def remove_idle_lock(path):
    """Remove the xphd lock file ``path`` when no process holds it (True if removed).

    Only for a folder a refused command made a moment ago and now removes again: there,
    no other process has had a reason to open the lock, so removing it cannot leave one
    holding a lock file that no longer has a name (the rule everywhere else: a lock file
    is kept)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NONBLOCK | _NOFOLLOW)
    except OSError:
        return False
    try:
        if not (stat.S_ISREG(os.fstat(fd).st_mode)
                and os.pread(fd, len(_LOCK_MARK) + 1, 0) in (b"", _LOCK_MARK)):
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        os.unlink(path)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def _check_lock_file(path):
    """Refuse, without opening it, what :class:`ExclusiveLock` would refuse at ``path``."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISLNK(info.st_mode):
        raise _foreign(path, "a symbolic link where xphd's lock file belongs")
    if not stat.S_ISREG(info.st_mode):
        raise _foreign(path, "not a regular file where xphd's lock file belongs")
    with open(path, "rb") as fh:  # a regular file, not a link (lstat above)
        head = fh.read(len(_LOCK_MARK))
    if head and head != _LOCK_MARK:
        raise _foreign(path, "a file of yours where xphd's lock file belongs")


# --- ownership --------------------------------------------------------------------------

def _sha256(path):
    """sha256 (hex) of the regular file ``path``, read without following a link."""
    digest = hashlib.sha256()
    fd = os.open(path, os.O_RDONLY | _NOFOLLOW)
    with os.fdopen(fd, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _marked(path):
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | _NOFOLLOW)
    except OSError:
        return False
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            return False
        head = fh.read(_MARK_BYTES)
    return any(mark in head for mark in _MARKS)


def _empty_manifest():
    return {"xphd_files": 1, "files": {}, "pending": None}


def _read_manifest(folder):
    """The folder's manifest (an empty one when there is none); refuse a foreign one."""
    path = Path(folder) / MANIFEST
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | _NOFOLLOW)
    except FileNotFoundError:
        return _empty_manifest()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _foreign(path, "a symbolic link where xphd's manifest belongs") from None
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise _foreign(path, "not a regular file where xphd's manifest belongs")
        text = fh.read()
    try:
        manifest = json.loads(text)
    except ValueError:
        manifest = None
    if not (isinstance(manifest, dict) and manifest.get("xphd_files") == 1
            and isinstance(manifest.get("files"), dict)):
        raise _foreign(path, "not xphd's manifest of the files it wrote")
    manifest.setdefault("pending", None)
    return manifest


def _problem(path, manifest, companions=()):
    """Why xphd may not replace ``path`` (a phrase), or None when it may."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    if stat.S_ISLNK(info.st_mode):
        return "a symbolic link where xphd writes a file"
    if not stat.S_ISREG(info.st_mode):
        return "not a regular file where xphd writes one"
    entry = manifest["files"].get(path.name)
    if entry is not None and entry.get("sha256") is None:  # a sweep: its blocks' checksums
        return None
    if entry is not None:
        return None if _sha256(path) == entry.get("sha256") else "changed since xphd wrote it"
    # written before the manifest (or by an xphd of 0.1): its mark, or its set's
    if _marked(path) or any(_marked(path.with_name(name)) for name in companions
                            if name != path.name and name not in manifest["files"]):
        return None
    return "not a file xphd wrote"


def is_xphd_file(path, companions=()):
    """True when xphd may replace ``path``: absent, or a file xphd wrote there.

    Parameters
    ----------
    path : path
        The file.
    companions : sequence of str
        Names of the other files of its set in the same folder (a file of a version
        before the manifest counts as xphd's when one of them carries xphd's mark).
    """
    path = Path(path)
    return _problem(path, _read_manifest(path.parent), companions) is None


def refuse_foreign(paths, companions=None):
    """Raise :class:`ForeignFileError` for the first of ``paths`` xphd may not replace;
    a command calls it before its work, so a refusal costs nothing.

    Parameters
    ----------
    paths : sequence of path
        Files the command will write (each in its folder's set).
    companions : sequence of str, optional
        The names of the set (default: the names of ``paths``).
    """
    paths = [Path(p) for p in paths]
    names = tuple(companions if companions is not None else (p.name for p in paths))
    manifests = {}
    for path in paths:
        folder = path.parent
        if folder not in manifests:
            manifests[folder] = _read_manifest(folder)
            _check_lock_file(folder / _COMMIT_LOCK)  # taken at the commit, after the work
        problem = _problem(path, manifests[folder], names)
        if problem:
            raise _foreign(path, problem)


# --- writing ----------------------------------------------------------------------------

def _create_exclusive(path):
    """Create ``path`` empty (never an existing file, never through a link)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW, 0o666)
    os.close(fd)


def _write_bytes(path, data):
    """Write ``data`` into the file xphd just created at ``path`` and sync it."""
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC | _NOFOLLOW)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def create_file(path, data, sync=True):
    """Create ``path`` holding ``data``: never an existing file, never through a link (a
    temporary of xphd's own, renamed into place by the caller).

    Parameters
    ----------
    path : path
        The new file.
    data : bytes-like or sequence of bytes-like
        The content, or its pieces in order (written without joining them).
    sync : bool
        Sync the file to the disk before returning (a file that carries checksums of its
        own, checked when read back, can skip it).
    """
    pieces = [data] if isinstance(data, (bytes, bytearray, memoryview)) else list(data)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            for piece in pieces:
                fh.write(piece)
            if sync:
                fh.flush()
                os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(path)
        raise


def _sync_folder(folder):
    with contextlib.suppress(OSError):  # not every file system syncs a folder
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _temporary(target):
    return target.with_name(f".{target.name}.xphd-{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _write_manifest(folder, manifest):
    path = Path(folder) / MANIFEST
    tmp = _temporary(path)
    _create_exclusive(tmp)
    try:
        _write_bytes(tmp, (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
        os.replace(tmp, path)  # rename: a link at the manifest's name is replaced, not followed
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _sync_folder(folder)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process: alive
        return True
    return True


def _settle(folder, manifest):
    """Complete the set the manifest names as pending (rename its staged files into
    place, remove the files it drops) and remove the temporaries of dead writers;
    return the manifest as written.  Called with the folder's commit lock held."""
    folder = Path(folder)
    pending = manifest.get("pending")
    if pending:
        for name, entry in pending["files"].items():
            staged, target = folder / entry["staged"], folder / name
            with contextlib.suppress(FileNotFoundError):  # renamed before the kill
                os.replace(staged, target)
            with contextlib.suppress(OSError):
                if _sha256(target) == entry["sha256"]:
                    old = manifest["files"].get(name, {})
                    manifest["files"][name] = {"sha256": entry["sha256"],
                                               "set": pending["set"] or old.get("set")}
        for name in pending["remove"]:
            entry = manifest["files"].pop(name, None)
            target = folder / name
            with contextlib.suppress(OSError):
                if entry and stat.S_ISREG(os.lstat(target).st_mode) \
                        and _sha256(target) == entry["sha256"]:
                    os.unlink(target)
        manifest["pending"] = None
        _write_manifest(folder, manifest)
    for path in folder.glob(".*.tmp"):  # staged by a writer killed before its commit
        m = _STAGED.match(path.name)
        if m and int(m["pid"]) != os.getpid() and not _alive(int(m["pid"])):
            with contextlib.suppress(OSError):
                os.unlink(path)
    return manifest


def _commit_lock(folder):
    return ExclusiveLock(Path(folder) / _COMMIT_LOCK, None, wait=True)


def settle_outputs(folder):
    """Complete an output set a kill interrupted in ``folder`` (a reader calls it before
    reading), and remove the temporaries of a writer killed before its commit: afterwards
    the folder holds one whole set of each command.  Nothing is done (and nothing is
    created) when there is nothing to complete."""
    folder = Path(folder)
    leftovers = any(_STAGED.match(p.name) for p in folder.glob(".*.tmp"))
    if not (leftovers or (folder / MANIFEST).exists() and _read_manifest(folder)["pending"]):
        return
    with _commit_lock(folder):
        _settle(folder, _read_manifest(folder))


def record_written(path, set_name):
    """Name ``path`` in its folder's manifest as a file xphd wrote, without its hash: a
    file that carries checksums of its own (a sweep: one per block), too large to hash
    at every write, that xphd may replace even when it is damaged."""
    path = Path(path)
    with _commit_lock(path.parent):
        manifest = _settle(path.parent, _read_manifest(path.parent))
        manifest["files"][path.name] = {"sha256": None, "set": set_name}
        _write_manifest(path.parent, manifest)


class _OutputSet:
    """The files of one command in one folder, staged until :meth:`commit`."""

    def __init__(self, folder, name, members):
        self.folder = Path(folder)
        self.name = name
        self.members = tuple(members)
        self.staged = {}  # target name -> staged path

    def stage(self, target):
        """A new temporary for ``target`` (a Path in the set's folder) to be written."""
        if target.name in self.staged:  # written twice in one set: the last one counts
            self.unstage(target.name)
        refuse_foreign([target], self.members + (target.name,))
        tmp = _temporary(target)
        _create_exclusive(tmp)
        self.staged[target.name] = tmp
        return tmp

    def unstage(self, name):
        with contextlib.suppress(OSError):
            os.unlink(self.staged.pop(name))

    def discard(self):
        for name in list(self.staged):
            self.unstage(name)

    def commit(self):
        if not self.staged:
            return
        hashes = {}
        for name, tmp in self.staged.items():  # what the manifest names is on the disk
            fd = os.open(tmp, os.O_RDONLY | _NOFOLLOW)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            hashes[name] = _sha256(tmp)
        with _commit_lock(self.folder):
            manifest = _settle(self.folder, _read_manifest(self.folder))
            companions = self.members + tuple(self.staged)
            for name in self.staged:  # again, under the lock: nothing foreign is replaced
                problem = _problem(self.folder / name, manifest, companions)
                if problem:
                    raise _foreign(self.folder / name, problem)
            drop = [n for n, e in manifest["files"].items()
                    if self.name is not None and e.get("set") == self.name
                    and n not in self.staged]
            manifest["pending"] = {"set": self.name, "remove": drop, "files": {
                name: {"sha256": hashes[name], "staged": tmp.name}
                for name, tmp in self.staged.items()}}
            _write_manifest(self.folder, manifest)  # the commit point
            self.staged = {}
            _settle(self.folder, manifest)


_ACTIVE = {}  # folder (absolute) -> the open output sets there, innermost last


def _key(folder):
    return os.path.abspath(folder)


@contextlib.contextmanager
def output_set(folder, name, members=()):
    """Write a command's files in ``folder`` as one set (see the module's docstring).

    Inside the block, every :func:`replaced_atomically` (and :func:`write_text_atomic`)
    of a file in ``folder`` is staged; at the end of the block they replace the files of
    the set before at once, and the set's files that were not written again are removed.
    An exception discards the staged files: the old set stays.

    Parameters
    ----------
    folder : path
        The output folder (created if missing).
    name : str
        The set's name ("pareto", "recommend", ...); files of an earlier set of that
        name that this one does not write are removed at the commit.
    members : sequence of str
        The names the set writes when complete, checked before the work
        (:func:`refuse_foreign`).
    """
    folder = Path(folder)
    members = tuple(members)
    settle_outputs(folder)
    refuse_foreign([folder / m for m in members], members)
    folder.mkdir(parents=True, exist_ok=True)
    entry = _OutputSet(folder, name, members)
    stack = _ACTIVE.setdefault(_key(folder), [])
    stack.append(entry)
    try:
        yield entry
    except BaseException:
        stack.remove(entry)
        entry.discard()
        raise
    stack.remove(entry)
    targets = list(entry.staged) or list(members) or [MANIFEST]
    of_temporary = {tmp.name: name for name, tmp in entry.staged.items()}
    try:
        entry.commit()
    except OSError as exc:
        entry.discard()
        # the user asked for the set's files: name the one that failed (a rename names
        # the temporary first, its target second), else the first
        names = [Path(f).name for f in (exc.filename, exc.filename2) if f]
        failed = next((of_temporary.get(n, n) for n in names
                       if of_temporary.get(n, n) in targets), None)
        named = folder / (failed or targets[0])
        raise OSError(exc.errno, exc.strerror, str(named)) from None
    except BaseException:
        entry.discard()
        raise


@contextlib.contextmanager
def replaced_atomically(path):
    """Yield a new temporary path beside ``path`` to write; on success it replaces
    ``path`` (a rename: never half-written; inside :func:`output_set`, with the rest of
    the set), on failure it is removed.  A file at ``path`` that xphd did not write is
    refused (:class:`ForeignFileError`), and a file-system error names ``path``, the file
    the user asked for, not the temporary one."""
    path = Path(path)
    stack = _ACTIVE.get(_key(path.parent))
    try:
        if stack:
            tmp = stack[-1].stage(path)
            try:
                yield tmp
            except BaseException:
                stack[-1].unstage(path.name)
                raise
            return
        with output_set(path.parent, None) as single:
            yield single.stage(path)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None


def read_pending(path):
    """The bytes of ``path`` as the open output set will write it: its staged temporary
    when the set in its folder has written it already, else the file on the disk (for a
    page that embeds the figures of its own set)."""
    path = Path(path)
    for entry in reversed(_ACTIVE.get(_key(path.parent), [])):
        if path.name in entry.staged:
            return Path(entry.staged[path.name]).read_bytes()
    return path.read_bytes()


def write_text_atomic(path, text):
    """Write ``text`` (UTF-8) to ``path`` through :func:`replaced_atomically`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replaced_atomically(path) as tmp:
        _write_bytes(tmp, text.encode("utf-8"))


class SharedLock(ExclusiveLock):
    """A shared lock on ``path`` for the length of a ``with`` block: the worker processes
    of one run hold it together, and :func:`wait_unshared` tells when the last of them
    is gone.  Created, checked and kept as :class:`ExclusiveLock`'s file."""

    _mode = fcntl.LOCK_SH

    def __init__(self, path):
        super().__init__(path, refusal=lambda: None, wait=True)


def wait_unshared(path, seconds, on_wait=None):
    """Wait up to ``seconds`` until no process holds a :class:`SharedLock` on ``path``;
    True when none does (or the file does not exist).  ``on_wait()`` is called once if
    one has to wait."""
    path = Path(path)
    _check_lock_file(path)
    try:  # for writing: where flock is emulated by fcntl (NFS), LOCK_EX needs it
        fd = os.open(path, os.O_RDWR | os.O_NONBLOCK | _NOFOLLOW | os.O_CLOEXEC)
    except FileNotFoundError:
        return True
    with os.fdopen(fd, "r+b", buffering=0) as handle:
        deadline = time.monotonic() + seconds
        waited = False
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return True  # closing the handle releases it at once
            except BlockingIOError:  # held; any other error is raised
                if time.monotonic() >= deadline:
                    return False
                if not waited and on_wait is not None:
                    on_wait()
                waited = True
                time.sleep(0.2)


def write_json_atomic(path, data):
    """Write JSON through :func:`write_text_atomic`: never half-written, never over a file
    xphd did not write.

    Non-finite floats are written as the strings "inf", "-inf", "nan": the file is
    strict JSON that every reader accepts."""
    text = json.dumps(finite_json(data), indent=2, default=str, allow_nan=False) + "\n"
    write_text_atomic(path, text)


def finite_json(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value
