"""Signals and process lifetimes: interrupts that never land inside a library, and child
processes that never outlive their owner.

- ``deferred()``: while its block runs, SIGINT and SIGTERM only note that they came; when it
  ends, each one noted is raised again (``signal.raise_signal``), so the handler in place then
  runs, in plain Python, after the block.  Around calls into Ray's C++ core: a handler that
  raises there (``KeyboardInterrupt`` out of ``ray.wait``, from Ray's own check for signals)
  unwinds through Ray's internals midway.  A blocking wait inside the block must use a short
  timeout and loop, so that a signal is raised within that timeout.
- ``die_with_parent(parent)``: in a child (a pool worker), end this process as soon as its
  parent is gone, however the parent ended (``kill -9`` included): Linux's
  ``PR_SET_PDEATHSIG`` where it applies, and in any case a thread that checks
  ``os.getppid()`` every ``PARENT_POLL_S``.
- ``OwnedTree``: a command run under a watchdog process that kills the command and every
  process it started, orphans included, as soon as its owner (this process) is gone or
  ``stop()`` is called (``ray_backend.RaySession``: the local Ray, whose agents and idle
  workers otherwise outlive a killed driver by a minute).  Linux only (``/proc``,
  ``PR_SET_CHILD_SUBREAPER``).

Run as ``python -c ... _watch(command)`` by ``OwnedTree``; it imports nothing heavy.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time

__all__ = ["PARENT_POLL_S", "OwnedTree", "deferred", "descendants", "die_with_parent"]

PARENT_POLL_S = 0.5  # how often an orphaned worker notices, where PDEATHSIG does not apply
_PR_SET_PDEATHSIG = 1
_PR_SET_CHILD_SUBREAPER = 36
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class deferred:  # noqa: N801 (used as a function: ``with deferred():``)
    """SIGINT and SIGTERM wait until the block has ended (module docstring); a no-op outside
    the main thread (Python runs signal handlers in the main thread only)."""

    def __enter__(self) -> deferred:
        self.received: list[int] = []
        self.previous: dict = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._note) for s in _SIGNALS}
        return self

    def _note(self, signum, frame) -> None:
        self.received.append(signum)

    def __exit__(self, *exc) -> None:
        for sig, old in self.previous.items():
            if signal.getsignal(sig) == self._note:  # a handler set inside the block stays
                signal.signal(sig, signal.SIG_DFL if old is None else old)
        first = None
        for sig in dict.fromkeys(self.received):  # each handler runs, out here; the first
            try:  # exception one raises is raised when all have run
                signal.raise_signal(sig)
            except BaseException as error:  # noqa: BLE001 (re-raised below)
                first = first or error
        if first is not None:
            raise first


def _prctl(option: int, value: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(option, value, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _deathsig():
    """A ``preexec_fn`` asking for SIGKILL when the parent (thread) dies, or None."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    prctl = ctypes.CDLL(None).prctl  # looked up before the fork: the child only calls it
    return lambda: prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def die_with_parent(parent: int, *, deathsig: bool = True) -> None:
    """End this process (``os._exit``, no cleanup) once ``parent`` is no longer its parent.

    ``deathsig``: also ask Linux for SIGKILL when the parent dies.  The kernel sends it when
    the *thread* that started this process ends, so pass it only when that thread was its
    parent's main thread (which lives as long as the process); the polling thread covers
    every other case, within ``PARENT_POLL_S``."""
    if deathsig:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # gone before the line above took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _table() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, state) of every process in /proc."""
    table = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat", "rb") as stat:
                    fields = stat.read().rsplit(b")", 1)[1].split()
            except OSError:  # ended meanwhile
                continue
            table[int(name)] = (int(fields[1]), fields[0].decode())
    return table


def descendants(root: int, *, zombies: bool = False) -> list[int]:
    """PIDs of ``root``'s descendants now (Linux /proc), zombies only if asked."""
    table = _table()
    children: dict[int, list[int]] = {}
    for pid, (ppid, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    found, todo = [], list(children.get(root, []))
    while todo:
        pid = todo.pop()
        if zombies or table[pid][1] != "Z":
            found.append(pid)
        todo.extend(children.get(pid, []))
    return found


def _kill_descendants(timeout_s: float = 5.0) -> None:
    """SIGKILL every descendant of this process and reap them, until none is left (a
    subreaper gets the orphans of the ones it kills, so it sees those too)."""
    deadline = time.monotonic() + timeout_s
    while True:
        alive = descendants(os.getpid())
        for pid in alive:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):
            while os.waitpid(-1, os.WNOHANG)[0]:
                pass
        if not alive or time.monotonic() > deadline:
            return
        time.sleep(0.02)


def _watch(command: list[str]) -> None:
    """The watchdog (``OwnedTree``): run ``command`` (its stdout is ours, its stdin empty),
    then wait for EOF on our stdin (the owner closed it, or died) or for the command to end;
    then kill the whole tree and exit."""
    _prctl(_PR_SET_CHILD_SUBREAPER, 1)  # orphans of the tree become our children
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:  # the command dies with us even if we are killed before we can kill it
        child = subprocess.Popen(command, stdin=subprocess.DEVNULL, preexec_fn=_deathsig())
        while child.poll() is None:
            ready, _, _ = select.select([0], [], [], PARENT_POLL_S)
            if ready and not os.read(0, 4096):
                break  # the owner is gone, or asked us to stop
    finally:
        _kill_descendants()


class OwnedTree:
    """``command`` run under a watchdog (module docstring) in a session of its own (a
    terminal's Ctrl-C and signals to this process group do not reach it: the owner decides
    when it ends).  ``readline()`` reads the command's stdout; ``stop()`` ends it all.

    Killing the watchdog itself with SIGKILL kills the command (PDEATHSIG), not what the
    command started; SIGTERM to the watchdog kills it all."""

    def __init__(self, command: list[str], env: dict | None = None):
        package_parent = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        code = (
            f"import sys; sys.path.insert(0, {package_parent!r}); "
            "from stiffflop_sim.interrupts import _watch; _watch(sys.argv[1:])"
        )
        self._stderr = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [sys.executable, "-c", code, *command],
            stdin=subprocess.PIPE,  # its EOF ends the tree: closed by stop(), or by our death
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            start_new_session=True,
        )

    def readline(self, timeout_s: float) -> str:
        """The command's next line of stdout ("" if it ended, or wrote none in time)."""
        stdout = self.process.stdout
        ready, _, _ = select.select([stdout], [], [], timeout_s)
        return stdout.readline().decode().strip() if ready else ""

    def stderr_tail(self) -> str:
        """The last line the command or the watchdog wrote on stderr."""
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else ""

    def stop(self, timeout_s: float = 10.0) -> None:
        """Kill the command and all it started: wait (at most ``timeout_s``) until the
        watchdog has done so; with 0, return at once and let it finish on its own."""
        process = self.process
        with contextlib.suppress(OSError):
            process.stdin.close()
        process.stdout.close()
        self._stderr.close()
        if timeout_s > 0:
            try:
                process.wait(timeout_s)
            except subprocess.TimeoutExpired:  # stuck: its tree is left to the kernel
                process.kill()
                process.wait()
