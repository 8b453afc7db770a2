"""Split a recording into successive bags by size or duration, so a day's work is not one 3 GB file.

Each piece is a complete rosbag2 (MCAP) bag of its own, readable and recoverable alone: the first at the bag
path, the next ones beside it as `<path>_1`, `<path>_2`, ... Their metadata custom_data says which run and
which piece they are (`split_base`, `split_index`). A piece starts with the last message of every latched
(transient local) topic, at its original receive time, as a late-joining subscriber would get it: the
scenario, the robots' statuses and the interaction plan are known from the first message of every piece.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import Qos

from aliquot_planner.recording.writer import BagWriter


@dataclass(frozen=True)
class SplitPolicy:
    """When a piece is full: max_bytes [B] of MCAP file or max_duration_s [s] of receive time (0 = no limit)."""

    max_bytes: int = 0
    max_duration_s: float = 0.0

    def __post_init__(self) -> None:
        if self.max_bytes < 0 or not (self.max_duration_s >= 0.0):
            raise ValueError(f"split limits must be >= 0 (0 = no limit), got {self.max_bytes} B, "
                             f"{self.max_duration_s} s")
        if 0 < self.max_bytes < 64 * 1024:
            raise ValueError(f"max_bytes {self.max_bytes} B is below one MCAP chunk (64 KiB): every message "
                             "would start a bag")
        if 0.0 < self.max_duration_s < 1.0:
            raise ValueError(f"max_duration_s {self.max_duration_s} s is below 1 s")

    @property
    def enabled(self) -> bool:
        return self.max_bytes > 0 or self.max_duration_s > 0.0

    def full(self, size_bytes: int, start_ns: int | None, t_ns: int) -> bool:
        """True when a piece of size_bytes whose first message came at start_ns must end before t_ns."""
        if start_ns is None:
            return False  # an empty piece takes the message, whatever its size
        if self.max_bytes and size_bytes >= self.max_bytes:
            return True
        return bool(self.max_duration_s) and (t_ns - start_ns) * 1e-9 >= self.max_duration_s


def piece_path(base: Path, index: int) -> Path:
    """The bag directory of piece `index` (0: the base path itself)."""
    return base if index == 0 else base.with_name(f"{base.name}_{index}")


class SplitBagWriter:
    """BagWriter's interface over successive pieces; topics, QoS and custom data carry over to each."""

    def __init__(self, path: Path | str, policy: SplitPolicy, *, fsync: bool = True,
                 custom_data: dict[str, str] | None = None):
        self.base = Path(path)
        self.policy = policy
        self.fsync = fsync
        self.custom = dict(custom_data or {})
        self.index = 0
        self.paths: list[Path] = []
        self._topics: dict[str, tuple[str, list[Qos]]] = {}
        self._latched_last: dict[str, tuple[int, bytes]] = {}
        self._is_latched: dict[str, bool] = {}
        self.written = 0
        self._split = policy.enabled
        self._start_ns: int | None = None
        self._bag = self._open(0)

    def _open(self, index: int) -> BagWriter:
        path = piece_path(self.base, index)
        if path.exists():
            raise FileExistsError(f"bag piece {path} exists already")
        custom = dict(self.custom, split_base=self.base.name, split_index=str(index)) if self.policy.enabled \
            else self.custom
        bag = BagWriter(path, fsync=self.fsync, custom_data=custom)
        self.paths.append(path)
        self._start_ns = None
        for topic, (msgtype, offered) in self._topics.items():
            bag.add_topic(topic, msgtype, offered)
        return bag

    @property
    def path(self) -> Path:
        """The piece being written."""
        return self._bag.path

    @property
    def pending(self) -> int:
        return self._bag.pending

    def size_bytes(self) -> int:
        """Bytes of the current piece's MCAP: on disk plus the open chunk."""
        st = self._bag._writer.storage
        if st is None:
            return 0
        return int(st.bio.tell()) + int(st.chunk.bio.tell())

    def connection(self, topic: str):
        return self._bag.connection(topic)

    def add_topic(self, topic: str, msgtype: str, offered_qos: list[Qos]):
        self._topics[topic] = (msgtype, list(offered_qos))
        # Latched: every publisher offers transient local (what a late joiner gets the last sample of).
        self._is_latched[topic] = bool(offered_qos) and all(q.durability.name == "TRANSIENT_LOCAL"
                                                            for q in offered_qos)
        return self._bag.add_topic(topic, msgtype, offered_qos)

    def write(self, topic: str, t_ns: int, raw: bytes) -> None:
        """Append one message; first start the next piece when the current one is full."""
        if self._split and self.policy.full(self.size_bytes(), self._start_ns, t_ns):
            self.rotate()
        self._bag.write(topic, t_ns, raw)
        self.written += 1
        if self._start_ns is None:
            self._start_ns = int(t_ns)
        if self._split and self._is_latched[topic]:
            self._latched_last[topic] = (int(t_ns), raw)

    def rotate(self) -> None:
        """Close the current piece and start the next, repeating the latched topics' last messages."""
        self._bag.close()
        self.index += 1
        self._bag = self._open(self.index)
        for topic, (t, raw) in sorted(self._latched_last.items(), key=lambda kv: kv[1][0]):
            self._bag.write(topic, t, raw)
        # The repeats open the piece but do not start its duration clock: they are carried-over state.

    def counts(self) -> dict[str, int]:
        return self._bag.counts()

    def flush(self) -> None:
        self._bag.flush()

    def close(self) -> None:
        self._bag.close()

    @property
    def closed(self) -> bool:
        return self._bag.closed

    def __enter__(self) -> SplitBagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
