"""run.json as the run record writes it (hil/bench/run_record.py): the keys in their order, a field
never set left out, a list the bench started keeping ("notes") written even when empty, and an
exit code taken while the process still ran written as null."""
from hil.bench.run_record import UNRECORDED, ProcessRecord, RunRecord, ready_record


def _record() -> RunRecord:
    return RunRecord(scenario="s.toml", started="2026-01-01T00:00:00+00:00", argv=["hil-bench", "run"],
                     bus="udp_multicast", mode="lockstep", speedup=0.0, firmware="python", core="python", time_epoch=1.5,
                     versions={"python": "3.11"})


def test_unset_fields_are_left_out_and_the_order_is_the_runs():
    rec = _record()
    assert list(rec.as_json()) == ["scenario", "started", "argv", "bus", "mode", "speedup", "firmware",
                                   "core", "time_epoch", "versions"]
    rec.error = "boom"
    rec.node_ready = ready_record("boot-up", 0.12345)
    rec.mavlink = {"firmware": "udpout:127.0.0.1:14550"}
    got = rec.as_json()
    assert list(got)[-3:] == ["mavlink", "node_ready", "error"]
    assert got["node_ready"] == {"nmt_state": "boot-up", "wall_s": 0.123}


def test_notes_exist_once_started_even_empty():
    rec = _record()
    rec.add_notes([])
    assert rec.as_json()["notes"] == []
    rec.add_notes(["a"])
    rec.add_notes(["b"])
    assert rec.as_json()["notes"] == ["a", "b"]


def test_process_records_keep_null_exit_codes_and_leave_out_unrecorded_ones():
    waiting = ProcessRecord("plant", argv=["x"])
    assert waiting.as_json() == {"name": "plant", "argv": ["x"]}
    waiting.exit_code = None           # taken while the process still ran
    waiting.ended = "terminated"
    assert waiting.as_json() == {"name": "plant", "argv": ["x"], "exit_code": None, "ended": "terminated"}
    external = ProcessRecord("firmware", external=True, ended="not started by the bench")
    assert external.as_json() == {"name": "firmware", "external": True, "ended": "not started by the bench"}
    assert external.exit_code is UNRECORDED
    rec = _record()
    rec.processes = [waiting, external]
    assert rec.as_json()["processes"][1] == external.as_json()
