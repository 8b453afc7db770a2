"""A serial null-modem cable in pure Python: two pseudo-terminals joined by a relay thread.

One openpty pair is not enough (the master side has no path pyserial can open), so two pairs are opened
and their masters relayed both ways. With baudrate set, the relay paces each direction to the line's
byte time (start + 8 data + stop bits), so timing figures over the pty match a real RS-485 line.
"""
from __future__ import annotations

import os
import select
import threading
import time
import tty


class PtyPair:
    """Two tty paths (.a, .b) wired to each other; use as a context manager or call close()."""

    def __init__(self, baudrate: float | None = None, char_bits: int = 10, process: bool = False):
        self.byte_s = (char_bits / float(baudrate)) if baudrate else 0.0
        self._m1, s1 = os.openpty()
        self._m2, s2 = os.openpty()
        for fd in (s1, s2):
            tty.setraw(fd)
        self._slaves = (s1, s2)
        self.a, self.b = os.ttyname(s1), os.ttyname(s2)
        self.bytes_relayed = 0
        self._stop_r, self._stop_w = os.pipe()
        self._line_free = {self._m1: 0.0, self._m2: 0.0}
        self._pid: int | None = None
        self._thread: threading.Thread | None = None
        if process:
            # A forked relay keeps the line timing free of this process's GIL (benchmarks); it only
            # selects, reads, sleeps and writes, then _exits.
            pid = os.fork()
            if pid == 0:
                try:
                    self._relay()
                finally:
                    os._exit(0)
            self._pid = pid
        else:
            self._thread = threading.Thread(target=self._relay, name="pty-relay", daemon=True)
            self._thread.start()

    def _relay(self) -> None:
        peer = {self._m1: self._m2, self._m2: self._m1}
        while True:
            try:
                ready, _, _ = select.select([self._m1, self._m2, self._stop_r], [], [])
            except (OSError, ValueError):
                return
            if self._stop_r in ready:
                return
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    continue  # the other side has not opened its end (EIO), or closed it
                if not data:
                    continue
                if self.byte_s:
                    # The line is busy until every earlier byte is out; this chunk ends len*byte_s later.
                    now = time.monotonic()
                    done = max(now, self._line_free[fd]) + len(data) * self.byte_s
                    self._line_free[fd] = done
                    delay = done - now
                    if delay > 0:
                        time.sleep(delay)
                try:
                    os.write(peer[fd], data)
                    self.bytes_relayed += len(data)
                except OSError:
                    pass

    def close(self) -> None:
        """Stop the relay and close every descriptor."""
        try:
            os.write(self._stop_w, b"x")
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._pid is not None:
            try:
                os.waitpid(self._pid, 0)
            except ChildProcessError:
                pass
            self._pid = None
        for fd in (self._m1, self._m2, *self._slaves, self._stop_r, self._stop_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> PtyPair:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
