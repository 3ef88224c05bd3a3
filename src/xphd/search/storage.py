"""Where optuna keeps a study's trials: the storage of a URL (a database, with optuna's
heartbeat) or the journal file of an output folder, the refusal of a database that is not
optuna's, the PostgreSQL schema lock, the folder lock, and the one-line error of a storage
optuna or sqlalchemy refused.  The journal's bytes on disk are :mod:`xphd.journal`'s.
"""
import contextlib
import warnings
from pathlib import Path

import optuna

from ..errors import StorageError, masked_url, without_secrets
from ..filelock import ExclusiveLock
from ..journal import check_journal
from .workers import GRACE_SECONDS, HEARTBEAT_SECONDS

__all__ = ["storage_for", "folder_lock", "naming_the_journal", "schema_lock",
           "unusable_storage"]


def _is_database_url(url):
    return "://" in url


def _in_memory(url):
    """Whether a database URL names an in-memory SQLite database (sqlite://, sqlite:///,
    sqlite+pysqlite:///:memory:, ...?mode=memory): nothing would be kept."""
    import sqlalchemy

    try:
        parsed = sqlalchemy.engine.make_url(url)
    except Exception:  # noqa: BLE001  not a URL sqlalchemy reads: _check_database says so
        return False
    if parsed.get_backend_name() != "sqlite":
        return False
    database = (parsed.database or "").strip()
    return (database in ("", ":memory:") or parsed.query.get("mode") == "memory"
            or database.startswith("file::memory:"))


def storage_for(out_dir, url=None):
    """The optuna storage: ``url`` when given, else a journal file in ``out_dir``.

    The journal is append-only with a file lock: a kill mid-write loses at most
    the record being written, never a finished trial (:func:`repair_journal` sets a
    torn tail aside), and several local processes can share it.  Database URLs get
    optuna's heartbeat, so that a dead worker's RUNNING trial is failed and retried
    by the others; an existing database with tables of its own is refused untouched.
    """
    if url is not None and not url.strip():
        raise StorageError("--storage: an empty URL; give a database URL "
                           "(sqlite:///file.db, postgresql://user@host/db) or leave "
                           "--storage out for the journal file")
    if url:
        if not _is_database_url(url):
            raise StorageError(f"--storage {masked_url(url)}: expected a database URL "
                               "(sqlite:///file.db, postgresql://user@host/db)")
        if _in_memory(url):
            raise StorageError(f"--storage {masked_url(url)}: an in-memory database keeps "
                               "nothing; name "
                               "a file: sqlite:///file.db")
        _check_database(url)
        with warnings.catch_warnings():  # heartbeats are "experimental" in optuna
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3)
            return optuna.storages.RDBStorage(
                url, heartbeat_interval=HEARTBEAT_SECONDS, grace_period=GRACE_SECONDS,
                heartbeat_stale_trial_callback=retry)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "optuna.journal"
    check_journal(path)
    backend = optuna.storages.journal.JournalFileBackend(str(path))
    return optuna.storages.journal.JournalStorage(backend)


def _check_database(url):
    """Refuse a database that holds tables and no optuna schema (before optuna adds its
    tables to it); nothing is written to it."""
    import sqlalchemy
    from sqlalchemy.pool import NullPool

    engine = sqlalchemy.create_engine(url, poolclass=NullPool)
    try:
        tables = set(sqlalchemy.inspect(engine).get_table_names())
    finally:
        engine.dispose()
    if tables and not {"studies", "trials", "version_info"} <= tables:
        shown = ", ".join(sorted(tables)[:4]) + (" ..." if len(tables) > 4 else "")
        raise StorageError(f"{masked_url(url)}: this database holds tables of its own "
                           f"({shown}) and no "
                           "optuna schema; refusing to add optuna's tables to it (use an "
                           "empty database or one made by optuna)")


@contextlib.contextmanager
def schema_lock(url):
    """Serialise optuna's schema creation among workers starting together on one
    PostgreSQL database (optuna's CREATE TABLE is not safe under concurrency, optuna
    issue 1092): a session-level advisory lock around the first storage creation."""
    if not url or not url.startswith("postgresql"):
        yield
        return
    import sqlalchemy
    from sqlalchemy.pool import NullPool

    engine = sqlalchemy.create_engine(url, poolclass=NullPool)
    try:
        with engine.connect() as conn:
            conn.execute(sqlalchemy.text("SELECT pg_advisory_lock(:key)"),
                         {"key": _ADVISORY_KEY})
            try:
                yield
            finally:
                conn.execute(sqlalchemy.text("SELECT pg_advisory_unlock(:key)"),
                             {"key": _ADVISORY_KEY})
    finally:
        engine.dispose()


# an arbitrary 63-bit number that names xphd's schema lock on a PostgreSQL server
_ADVISORY_KEY = 0x7870_6864_0001


def folder_lock(out_dir):
    """An exclusive lock on an output folder for the length of a run."""
    return ExclusiveLock(Path(out_dir) / ".xphd.lock", lambda: StorageError(
        f"{out_dir}: another xphd process is using this folder; use --jobs N for parallel "
        "work, or another --out"))


@contextlib.contextmanager
def naming_the_journal(out_dir, storage_url):
    """Give the journal's path to a file-system error that has none (optuna's journal
    writes raise a bare "No space left on device")."""
    try:
        yield
    except OSError as exc:
        if exc.filename or storage_url is not None:
            raise
        raise OSError(exc.errno, exc.strerror, str(Path(out_dir) / "optuna.journal")) from None


def unusable_storage(where, exc, url=None):
    """The one-line StorageError for a storage that optuna or sqlalchemy refused (a
    file-system error under a journal stays an OSError, naming the journal).

    Parameters
    ----------
    where : str
        The storage as the user named it (a URL without its password, or a journal path).
    exc : Exception
        What optuna, sqlalchemy or json raised.
    url : str, optional
        The URL as given: its password is masked in the reason, if the reason quotes it.
    """
    if isinstance(exc, OSError) and exc.errno is not None and "://" not in where:
        # a full disk or a read-only folder under the journal: say that, naming the file
        return OSError(exc.errno, exc.strerror, exc.filename or where)
    reason = without_secrets(str(exc).strip(), url)
    reason = reason.splitlines()[0][:200] if reason else ""
    return StorageError(f"{where}: not a usable optuna storage ({type(exc).__name__}"
                        f"{': ' + reason if reason else ''})")
