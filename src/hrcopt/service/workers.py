"""Several server processes on one port (``hrcopt serve --workers N``): a pre-fork supervisor.

The parent binds N listening sockets to the same address with ``SO_REUSEPORT`` (Linux spreads
new connections over them evenly), then forks one worker per socket. Each worker builds its
own application (its own SQLite connections: none is carried across ``fork``) and runs its own
uvicorn server on its socket. The parent accepts nothing itself: it keeps the sockets open,
starts a worker again on the same socket if one dies (so no connection is left waiting on a
socket without a server), and on SIGTERM or SIGINT stops every worker and waits for them.
A worker that dies within :data:`FAST_FAILURE_S` of its start failed to start: the next one on
its socket starts after a back-off (doubling from :data:`RESTART_BACKOFF_S` up to
:data:`MAX_RESTART_BACKOFF_S`), for as long as the parent lives. Only when the workers of every
socket have failed to start :data:`MAX_FAST_FAILURES` times in a row (none serves: they would
only die again) does the server stop with an error. A worker starts without the database's
write lock (:class:`hrcopt.study.session.Study` writes nothing to a study it served before), so
another program holding that lock cannot keep a replacement from starting.

Why it is correct for the study: a worker keeps no state of a session in memory. Every request
reads the session from the database and every turn is one write transaction committed before
the answer (:mod:`hrcopt.study.storage`), which SQLite's WAL mode serializes across processes,
and :meth:`hrcopt.study.storage.StudyStore.transaction` queues the writers of all the workers
on one lock file. The answer cache of ``POST /v1/decide`` is per worker, and the decision is a
pure function of the request, so any worker gives the same answer.
"""

from __future__ import annotations

import ctypes
import errno
import gc
import ipaddress
import os
import signal
import socket
import sys
import time
from collections.abc import Callable, Sequence

from hrcopt.errors import HrcoptError

#: a worker that dies this soon after its start failed to start
FAST_FAILURE_S = 2.0
#: after this many failed starts in a row of the workers of every socket the server stops
MAX_FAST_FAILURES = 3
#: the pause before the first start again after a failed start (it doubles with each one)
RESTART_BACKOFF_S = 0.25
#: the longest pause between two starts of a worker that keeps failing
MAX_RESTART_BACKOFF_S = 5.0
#: prctl(2) option: the signal a process gets when its parent dies (Linux)
_PR_SET_PDEATHSIG = 1
#: the cyclic garbage collector's thresholds in a server process (Python's default: 700, 10, 10)
GC_THRESHOLDS = (7000, 10, 10)


def settle_collector() -> None:
    """Make a server process ready to serve: the objects alive now (modules, the application)
    leave the cyclic garbage collector's generations for good (``gc.freeze``), and its youngest
    generation is collected after 7,000 new container objects instead of 700
    (:data:`GC_THRESHOLDS`). Each request leaves a few objects in the caches; the collections
    they trigger stop the process while they run (every request waiting meanwhile), and a full
    one walks every tracked object, most of them the application's own: frozen, they are
    walked no more, and young collections come ten times less often."""
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLDS)


def check_workers(workers: int) -> int:
    """``workers`` if it is a number of processes (1 or more), else a clear error."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise HrcoptError(f"--workers must be a whole number of server processes, 1 or more, got {workers!r}")
    return workers


def server_names(host: str, extra: Sequence[str] = ()) -> list[str] | None:
    """The names a request's Host header may give a server bound to ``host``: None (any) on
    loopback; beyond it the address itself, this machine's names and loopback's, the
    machine's addresses when bound to all of them (``0.0.0.0``, ``::``), and ``extra``
    (``hrcopt serve --allowed-host``: a name a proxy or DNS gives the server)."""
    try:
        address = ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        address = None
    if (address is not None and address.is_loopback) or host == "localhost":
        return None
    names = {host.strip("[]").lower(), "localhost", "127.0.0.1", "::1", socket.gethostname().lower(), socket.getfqdn().lower(),
             *(e.strip().lower() for e in extra)}
    if address is not None and address.is_unspecified:
        try:
            names.update(info[4][0] for info in socket.getaddrinfo(socket.gethostname(), None))
        except socket.gaierror:
            pass
    return sorted(names)


def _address(host: str, port: int) -> tuple:
    """(family, type, proto, address) to listen on, or a clear error for a host that is not an
    address of this machine."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise HrcoptError(f"--host {host!r}: not an address of this machine ({exc.strerror})") from None
    family, kind, proto, _, address = infos[0]
    return family, kind, proto, address


def _bind(where: tuple, reuse_port: bool, listen: bool, host: str, port: int) -> socket.socket:
    """A socket bound to ``where`` (and listening), or one clear error: the port is in use, or
    the address cannot be listened on."""
    family, kind, proto, address = where
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if reuse_port:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        sock.bind(address)
        if listen:
            sock.listen(2048)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise HrcoptError(f"--port {port}: the port is already in use on {host} (another server listens there); "
                              "stop it or choose another --port") from None
        raise HrcoptError(f"--host {host!r} --port {port}: cannot listen there: {exc.strerror}") from None
    sock.set_inheritable(True)
    return sock


def listening_sockets(host: str, port: int, count: int = 1) -> list[socket.socket]:
    """``count`` sockets listening on (host, port), or one clear error. One is a plain socket;
    several share the port with ``SO_REUSEPORT``, and the address is first bound without it,
    so that a port another server holds (an ``hrcopt serve --workers`` too) is refused rather
    than shared."""
    where = _address(host, port)
    if count == 1:
        return [_bind(where, False, True, host, port)]
    if not hasattr(socket, "SO_REUSEPORT"):
        raise HrcoptError("--workers above 1 needs SO_REUSEPORT, which this system does not have; use --workers 1")
    _bind(where, False, False, host, port).close()  # the probe
    sockets: list[socket.socket] = []
    try:
        for _ in range(count):
            sockets.append(_bind(where, True, True, host, port))
    except HrcoptError:
        for sock in sockets:
            sock.close()
        raise
    return sockets


def _die_with_parent(parent: int) -> None:
    """Ask the kernel to stop this worker if the supervisor dies (even by SIGKILL): no worker
    is left serving without it. Linux only; elsewhere the workers notice at their next start."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(0)


def supervise(sockets: list[socket.socket], serve: Callable[[socket.socket], None]) -> int:
    """Run ``serve(sock)`` in one forked worker per socket until SIGTERM or SIGINT; the exit
    status (0 after a stop asked for, 1 when the workers of every socket kept failing to start)."""
    parent = os.getpid()
    workers: dict[int, tuple[int, float]] = {}  # pid -> (socket index, start time)
    failures = [0] * len(sockets)  # failed starts in a row, per socket
    restarts: dict[int, float] = {}  # socket index -> when (monotonic) its next worker starts
    stopping = False

    def start(index: int) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the worker
            code = 0
            try:
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                signal.signal(signal.SIGINT, signal.default_int_handler)
                _die_with_parent(parent)
                for i, other in enumerate(sockets):
                    if i != index:
                        other.close()
                serve(sockets[index])
            except KeyboardInterrupt:
                pass
            except BaseException as exc:  # noqa: BLE001 - a worker reports and exits, never returns into the parent's code
                print(f"hrcopt: worker {os.getpid()} stopped: {type(exc).__name__}: {exc}", file=sys.stderr)
                code = 1
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        workers[pid] = (index, time.monotonic())

    def stop(signum, frame) -> None:  # noqa: ANN001
        nonlocal stopping
        if os.getpid() != parent:  # a worker between fork and its own handlers: the parent stops the others
            os._exit(0)
        stopping = True
        restarts.clear()
        for pid in list(workers):
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass

    def reap() -> int | None:
        """The next worker that died (waiting until one does, or until the next restart is due:
        None). While a restart is due, the workers are polled every 50 ms at most (none may be
        left to wait for: every socket's worker failed to start)."""
        while restarts:  # stop() empties it
            if workers:
                pid, _ = os.waitpid(-1, os.WNOHANG)
                if pid:
                    return pid
            wait = min(restarts.values()) - time.monotonic()
            if wait <= 0:
                return None
            time.sleep(min(wait, 0.05))
        return os.wait()[0]

    previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT)}
    status = 0
    try:
        for index in range(len(sockets)):
            if not stopping:
                start(index)
        while workers or restarts:
            try:
                pid = reap()
            except ChildProcessError:
                pid = None
                if not restarts:
                    break
            now = time.monotonic()
            for index, at in list(restarts.items()):
                if at <= now and not stopping:
                    del restarts[index]
                    start(index)
            if pid is None or pid not in workers:
                continue
            index, started = workers.pop(pid)
            if stopping:
                continue
            failures[index] = failures[index] + 1 if now - started < FAST_FAILURE_S else 0
            serving = any(now - at >= FAST_FAILURE_S for _, at in workers.values())
            if min(failures) >= MAX_FAST_FAILURES and not serving:
                print(f"hrcopt: error: the server workers failed to start {MAX_FAST_FAILURES} times in a row each; stopping",
                      file=sys.stderr)
                status = 1
                stop(signal.SIGTERM, None)
                continue
            if failures[index]:
                pause = min(RESTART_BACKOFF_S * 2 ** (failures[index] - 1), MAX_RESTART_BACKOFF_S)
                print(f"hrcopt: worker {pid} died {now - started:.1f} s after its start; starting another on the same socket "
                      f"in {pause:g} s", file=sys.stderr)
                restarts[index] = now + pause
            else:
                print(f"hrcopt: worker {pid} died; starting another on the same socket", file=sys.stderr)
                start(index)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for sock in sockets:
            sock.close()
    return status
