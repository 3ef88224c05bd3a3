"""The optuna journal file on disk: torn-record repair and the refusal of a file that is
not a journal (bytes and JSON only: optuna itself is the search room's).

A kill mid-write leaves at most one torn record at the journal's end (or glued to the
next writer's record); :func:`repair_journal` sets such records aside in a file of their
own and keeps every complete one, so no finished trial is lost.
"""
import contextlib
import datetime as _dt
import json
import os
import re
from pathlib import Path

from .errors import StorageError
from .filelock import create_file

__all__ = ["repair_journal", "check_journal", "prepare_journal"]


_RECORD_START = b'{"op_code"'


def _record_ok(line):
    if not line.endswith(b"\n"):
        return False
    try:
        record = json.loads(line)
    except ValueError:
        return False
    return isinstance(record, dict) and "op_code" in record


_TORN_OP = re.compile(rb'^\{"op_code":\s*(\d+)')


#: what a journal record of each optuna JournalOperation holds, for the note
_OPERATIONS = {0: "a study's creation", 1: "a study's deletion", 2: "a study attribute",
               3: "a study attribute", 4: "a trial's creation", 5: "a trial's parameter",
               6: "a trial's result", 7: "an intermediate value", 8: "a trial attribute",
               9: "a trial attribute", 10: "discarded trials"}


def _split_records(line):
    """A broken journal line as its pieces: the record prefixes a kill cut short, and the
    complete records a later writer glued to them (it appends after the torn bytes)."""
    starts = [m.start() for m in re.finditer(re.escape(_RECORD_START), line)]
    if not starts or starts[0] != 0:
        starts.insert(0, 0)
    return [line[i:j] for i, j in zip(starts, starts[1:] + [len(line)])]


def repair_journal(path):
    """Set aside the torn records of an optuna journal; return a one-line note, or None.

    A kill, power cut or full disk during a write leaves a record half-written, and a
    later writer appends after it; optuna then refuses the whole file.  Every complete
    record is kept, also those after a torn one and one glued to it; each torn record is
    moved to ``<journal>.torn-<time>`` (never deleted), and the note says what each
    held.  Dropping a torn record keeps the later records' trial ids: no reader could
    parse it, so no writer after it counted it when it numbered its trials."""
    path = Path(path)
    lines = path.read_bytes().splitlines(keepends=True)
    if all(_record_ok(line) for line in lines):
        return None
    kept, aside, what = [], [], []
    for number, line in enumerate(lines):
        if _record_ok(line):
            kept.append(line)
            continue
        pieces = _split_records(line)
        for index, piece in enumerate(pieces):
            complete = piece if piece.endswith(b"\n") else piece + b"\n"
            if _record_ok(complete):  # glued to a torn one, or cut before its newline
                kept.append(complete)
                continue
            aside.append(piece)
            op = _TORN_OP.match(piece)
            what.append(_OPERATIONS.get(int(op.group(1)), "an unknown record") if op
                        else "an unreadable record")
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    name = f"{path.name}.torn-{stamp}"
    n = 1
    while (path.parent / name).exists():  # two repairs in one second keep both
        n += 1
        name = f"{path.name}.torn-{stamp}-{n}"
    if aside:  # the torn records first, at a new name: never lost, never over a file
        create_file(path.parent / name, aside)
    # the journal is optuna's, appended to after this: a plain rename, not an xphd output
    tmp = path.with_name(f".{path.name}.{os.getpid()}.repair")
    create_file(tmp, kept)
    os.replace(tmp, path)
    if not what:  # only a last newline was missing
        return f"{path}: its last record lacked its newline (a cut write); completed"
    torn = len(what)
    return (f"{path}: {torn} torn record{'s' if torn > 1 else ''} (a kill or a full disk "
            f"during a write: {', '.join(what)}) set aside as {name}; {len(kept)} complete "
            f"records kept")


def check_journal(path):
    """Refuse, before optuna appends to it, a journal file that is not optuna's."""
    if not (path.exists() or path.is_symlink()):
        return
    if path.is_dir():
        raise StorageError(f"{path}: a folder where the optuna journal belongs; move it away "
                           "or pick another --out")
    if not path.is_file():  # a FIFO, a device, a dangling link: never opened
        raise StorageError(f"{path}: not a regular file where the optuna journal belongs; "
                           "move it away or pick another --out")
    if path.stat().st_size == 0:
        return
    with open(path, "rb") as fh:
        first = fh.readline(1 << 16)
    if not (_record_ok(first) or first.startswith(_RECORD_START)):
        raise StorageError(f"{path}: not an optuna journal; move it away or pick another --out")


def prepare_journal(out_dir):
    """Before a local run (the folder lock held): repair a torn journal, and remove the
    journal lock a killed process left (optuna would wait 30 s for it to go stale);
    return the repair's one-line note, or None."""
    path = Path(out_dir) / "optuna.journal"
    check_journal(path)
    if not path.is_file() or path.stat().st_size == 0:
        return None
    message = repair_journal(path)
    lock = path.with_name(path.name + ".lock")
    if lock.is_symlink() or lock.exists():
        with contextlib.suppress(OSError):
            lock.unlink()
    return message

