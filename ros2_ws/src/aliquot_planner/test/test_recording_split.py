"""Recording split by size or duration: every piece a complete bag, no message lost or doubled, the latched
topics' last messages repeated at the start of each new piece."""
import pytest
import yaml
from rosbags.rosbag2 import Reader

from aliquot_msgs_py.qos import EVENTS_QOS, LATCHED_QOS
from aliquot_planner.recording import qos as bq
from aliquot_planner.recording import recover
from aliquot_planner.recording.split import SplitBagWriter, SplitPolicy, piece_path
from aliquot_planner.recording.topics import typestore

TS = typestore()
STRING = "std_msgs/msg/String"
EVENTS, SCENARIO = "/aliquot/events/x", "/aliquot/scenario"


def _cdr(text):
    return TS.serialize_cdr(TS.types[STRING](data=text), STRING)


def _read(path):
    """Messages (topic, t_ns, text) as rosbags reads them, and metadata.yaml's custom_data."""
    with Reader(path) as r:
        out = [(c.topic, t, TS.deserialize_cdr(raw, c.msgtype).data) for c, t, raw in r.messages()]
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return out, {"custom_data": info.get("custom_data") or {}}


def _record(tmp_path, policy, n, step_ns, size=200):
    base = tmp_path / "run"
    with SplitBagWriter(base, policy, fsync=False, custom_data={"k": "v"}) as w:
        w.add_topic(SCENARIO, STRING, [bq.from_profile(LATCHED_QOS)])
        w.add_topic(EVENTS, STRING, [bq.from_profile(EVENTS_QOS)])
        for i in range(n):
            topic = SCENARIO if i % 50 == 0 else EVENTS
            w.write(topic, 10**9 + i * step_ns, _cdr(f"m{i:05d}" + "x" * size))
            if i % 97 == 0:
                w.flush()
    return base, w


def test_policy_limits():
    with pytest.raises(ValueError):
        SplitPolicy(-1, 0.0)
    with pytest.raises(ValueError):
        SplitPolicy(1000, 0.0)           # below one chunk: a bag per message
    with pytest.raises(ValueError):
        SplitPolicy(0, float("nan"))
    p = SplitPolicy(0, 10.0)
    assert not SplitPolicy().enabled and p.enabled
    assert not p.full(10**9, None, 10**12)        # an empty piece always takes the message
    assert not p.full(10**9, 0, 9_999_999_999) and p.full(0, 0, 10**10)
    assert SplitPolicy(1 << 20, 0.0).full(1 << 20, 5, 5)


def test_split_by_size_on_real_bags(tmp_path):
    base, w = _record(tmp_path, SplitPolicy(max_bytes=256 * 1024), n=3000, step_ns=1_000_000)
    assert len(w.paths) >= 3 and w.paths[0] == base and w.paths[1] == piece_path(base, 1)
    seen, repeats = [], 0
    for k, path in enumerate(w.paths):
        assert recover.is_complete(path)
        msgs, meta = _read(path)
        assert meta["custom_data"]["split_index"] == str(k) and meta["custom_data"]["split_base"] == "run"
        assert meta["custom_data"]["k"] == "v"
        if k:
            # The piece opens with the scenario in force, at the time it was received.
            last_scenario = [m for m in seen if m[0] == SCENARIO][-1]
            assert msgs[0] == last_scenario
            msgs = msgs[1:]
            repeats += 1
        seen += msgs
        # The limit is checked before each write: a piece overshoots by at most one chunk.
        assert path.joinpath(f"{path.name}.mcap").stat().st_size < 256 * 1024 + 2 * 1024 * 1024
    assert [m[2][:6] for m in seen] == [f"m{i:05d}" for i in range(3000)]   # none lost, none doubled
    assert repeats == len(w.paths) - 1


def test_split_by_duration(tmp_path):
    base, w = _record(tmp_path, SplitPolicy(max_duration_s=2.0), n=500, step_ns=20_000_000, size=10)  # 10 s
    assert len(w.paths) == 5
    for path in w.paths:
        msgs, _ = _read(path)
        own = [t for topic, t, _ in msgs if topic == EVENTS]
        assert (max(own) - min(own)) * 1e-9 < 2.0


def test_no_split_keeps_one_bag_without_split_fields(tmp_path):
    base, w = _record(tmp_path, SplitPolicy(), n=300, step_ns=10**8, size=10)
    assert w.paths == [base]
    msgs, meta = _read(base)
    assert len(msgs) == 300 and "split_index" not in meta["custom_data"]


def test_refuses_to_overwrite_a_piece(tmp_path):
    piece_path(tmp_path / "run", 1).mkdir()
    w = SplitBagWriter(tmp_path / "run", SplitPolicy(max_duration_s=1.0), fsync=False)
    w.add_topic(EVENTS, STRING, [bq.from_profile(EVENTS_QOS)])
    w.write(EVENTS, 0, _cdr("a"))
    with pytest.raises(FileExistsError):
        w.write(EVENTS, 2 * 10**9, _cdr("b"))
    w.close()
