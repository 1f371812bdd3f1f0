"""A worker process dies with its parent, so an orphan cannot go on solving a job (issue 18).

On Linux the kernel sends SIGKILL when the parent goes (``prctl(PR_SET_PDEATHSIG)``). That signal
follows the parent *thread* that started the child and exists only on Linux, so a watcher
thread also polls the parent id and leaves when the process has been re-parented.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading

log = logging.getLogger("worksite.worker")
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
PARENT_POLL_S = 0.5


def die_with_parent(parent_pid: int) -> None:
    """Arrange for this process to end when ``parent_pid`` does (call first thing in the child)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed (errno %s); relying on the parent watch", ctypes.get_errno())
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch, args=(parent_pid,), name="parent-watch", daemon=True).start()


def _watch(parent_pid: int) -> None:
    stop = threading.Event()
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != parent_pid:
            os._exit(1)
