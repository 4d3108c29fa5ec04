"""A throw-away local PostgreSQL server for a motion store: for tests and for trying it out.

:class:`LocalPostgres` runs the server binaries of the machine's PostgreSQL installation
(Debian/Ubuntu: ``apt-get install postgresql`` puts them in ``/usr/lib/postgresql/N/bin``,
not on ``PATH``): ``initdb`` into ``DIR/data`` (trust authentication for the user
``postgres``, UTF-8), then ``pg_ctl start`` listening on 127.0.0.1 only, on a free port, with
its Unix socket in ``DIR/socket`` and its log in ``DIR/server.log``. The server refuses to run
as root, so when the caller is root every command runs as the ``postgres`` system user
(``runuser -u postgres --``) and ``DIR`` is handed to that user. A second start on the same
``DIR`` reuses the cluster (the data survive a stop).

``motorbase db serve-local DIR`` does the same from the command line. It is a development
server: no password, reachable from this machine only; a fleet's shared store runs on a real
PostgreSQL installation (see ``docs/scale.md``).
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
from pathlib import Path

from ..errors import ParameterError, ServiceError

__all__ = ["LocalPostgres", "find_postgres_bin"]

_SERVICE_USER = "postgres"


def find_postgres_bin() -> Path | None:
    """The folder holding ``initdb`` and ``pg_ctl``: on ``PATH``, else the newest
    ``/usr/lib/postgresql/*/bin``; ``None`` when PostgreSQL is not installed."""
    on_path = shutil.which("pg_ctl")
    if on_path and shutil.which("initdb"):
        return Path(on_path).parent
    found = [Path(p) for p in glob.glob("/usr/lib/postgresql/*/bin")
             if (Path(p) / "initdb").exists() and (Path(p) / "pg_ctl").exists()]
    found.sort(key=lambda p: int(p.parent.name) if p.parent.name.isdigit() else 0)
    return found[-1] if found else None


def _free_port(host: str) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


class LocalPostgres:
    """One local PostgreSQL cluster in a folder; ``url`` points a :class:`MotionStore` at it.

    Parameters
    ----------
    directory : str or Path
        Holds ``data/`` (the cluster), ``socket/`` and ``server.log``; created if missing.
    port : int, optional
        TCP port on ``host``; default: a free one.
    host : str, default ``"127.0.0.1"``
        Listen address (loopback only by default).
    durable : bool, default True
        ``False`` turns off ``fsync`` and synchronous commit (faster, loses the last commits
        on a power cut: for tests only).

    Examples
    --------
    >>> with LocalPostgres("/tmp/pg") as server:          # doctest: +SKIP
    ...     store = MotionStore(server.url)
    """

    def __init__(self, directory: str | Path, *, port: int | None = None,
                 host: str = "127.0.0.1", durable: bool = True) -> None:
        self.directory = Path(directory).resolve()
        self.host = str(host)
        self.port = int(port) if port is not None else _free_port(self.host)
        self.durable = bool(durable)
        self.bin = find_postgres_bin()
        if self.bin is None:
            raise ServiceError(
                "PostgreSQL server binaries (initdb, pg_ctl) not found on PATH or in "
                "/usr/lib/postgresql/*/bin; install them with 'apt-get install -y postgresql'")
        self.as_root = hasattr(os, "geteuid") and os.geteuid() == 0

    @property
    def data(self) -> Path:
        return self.directory / "data"

    @property
    def url(self) -> str:
        """``postgresql://postgres@HOST:PORT/postgres``."""
        return f"postgresql://{_SERVICE_USER}@{self.host}:{self.port}/postgres"

    def database_url(self, name: str) -> str:
        """The URL of database ``name`` on this server."""
        return f"postgresql://{_SERVICE_USER}@{self.host}:{self.port}/{name}"

    def _run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        cmd = [str(self.bin / args[0]), *args[1:]]
        if self.as_root:
            cmd = ["runuser", "-u", _SERVICE_USER, "--", *cmd]
        proc = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=120)
        if check and proc.returncode != 0:
            log = self.directory / "server.log"
            tail = log.read_text(errors="replace")[-2000:] if log.exists() else ""
            raise ServiceError(f"{args[0]} failed (exit {proc.returncode}): "
                               f"{proc.stderr.strip() or proc.stdout.strip()}\n{tail}")
        return proc

    def _prepare(self) -> None:
        (self.directory / "socket").mkdir(parents=True, exist_ok=True)
        if not self.as_root:
            return
        try:
            import pwd
            user = pwd.getpwnam(_SERVICE_USER)
        except KeyError:
            raise ServiceError(
                f"running as root, the server needs the system user {_SERVICE_USER!r} "
                "(created by the Debian postgresql package; or: useradd --system postgres)"
            ) from None
        for path in (self.directory, *self.directory.rglob("*")):
            os.chown(path, user.pw_uid, user.pw_gid)
        check = subprocess.run(["runuser", "-u", _SERVICE_USER, "--", "test", "-w",
                                str(self.directory)], check=False, capture_output=True)
        if check.returncode != 0:
            raise ServiceError(f"{self.directory}: the {_SERVICE_USER!r} user cannot write "
                               "here; pick a folder whose parents it can enter (e.g. under /tmp)")

    def start(self) -> str:
        """Create the cluster if needed, start the server, wait until it accepts connections;
        return :attr:`url`."""
        if self.directory.exists() and not self.directory.is_dir():
            raise ParameterError(f"{self.directory}: not a folder")
        self._prepare()
        if not (self.data / "PG_VERSION").exists():
            self._run("initdb", "-D", str(self.data), "-U", _SERVICE_USER, "-A", "trust",
                      "-E", "UTF8", *([] if self.durable else ["--no-sync"]))
        options = (f"-c listen_addresses={self.host} -p {self.port} "
                   f"-k {self.directory / 'socket'} -c max_connections=200")
        if not self.durable:
            options += " -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
        self._run("pg_ctl", "-D", str(self.data), "-l", str(self.directory / "server.log"),
                  "-w", "-t", "60", "-o", options, "start")
        return self.url

    def stop(self) -> None:
        """Stop the server (fast shutdown); the cluster stays in ``DIR/data``."""
        if (self.data / "postmaster.pid").exists():
            self._run("pg_ctl", "-D", str(self.data), "-m", "fast", "-w", "stop", check=False)

    def create_database(self, name: str) -> str:
        """Create an empty database ``name`` (letters, digits, ``_``); return its URL."""
        if not name.replace("_", "").isalnum() or not name[0].isalpha():
            raise ParameterError(f"database name must be letters, digits and _, got {name!r}")
        try:
            import psycopg
        except ModuleNotFoundError:
            from ..errors import MissingExtraError
            raise MissingExtraError("psycopg", "fleet", "a PostgreSQL motion store") from None
        with psycopg.connect(self.url, autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.database_url(name)

    def __enter__(self) -> LocalPostgres:  # noqa: PYI034
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
