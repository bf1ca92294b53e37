"""What recover and inspect report about a damaged log: the messages kept and lost, the recovered
summary's samples and last log time, the recovery metadata's damaged records and times, the
printed duration."""

from __future__ import annotations

import json
import struct
from pathlib import Path

from quad_vtol.log import RunLogWriter, read_log
from quad_vtol.log.inspect import format_info, inspect_log
from quad_vtol.log.recover import RecoverResult, recover_log
from quad_vtol.log.scan import DamagedChunk
from quad_vtol.log.writer import partial_path

from .test_log import METADATA, step_values, write_log, write_steps


def test_a_recovered_logs_summary_counts_its_state_samples_and_its_last_time(tmp_path):
    path = tmp_path / "killed.mcap"
    w = RunLogWriter(path, METADATA, chunk_size=2048)
    write_steps(w, 0, 40)
    w.flush()                       # every message so far is in the partial file
    cut = tmp_path / "cut.mcap"     # what a SIGKILL leaves: no summary, no footer
    cut.write_bytes(partial_path(path).read_bytes())
    w.finish({"status": "completed"})
    result = recover_log(cut, tmp_path / "fixed.mcap")
    log = read_log(tmp_path / "fixed.mcap")
    assert len(log.topics["/quad/state"]["log_time_ns"]) == 40
    assert log.summary["status"] == "interrupted"
    last_ns = step_values(39)["t_ns"]
    assert result.last_time_ns == last_ns
    assert result.messages == 5 * 40            # copied: state, reference, control, disturbance, tf
    assert log.summary["metrics"]["samples"] == 40          # the /quad/state messages only
    assert log.summary["metrics"]["last_log_time_s"] == last_ns / 1e9   # s, exact division


MAGIC = b"\x89MCAP0\r\n"


def test_recover_reports_a_damaged_chunks_messages_and_times(tmp_path):
    data = bytearray(write_log(tmp_path / "run.mcap", chunk_size=2048).read_bytes())
    pos, chunks = len(MAGIC), []
    while pos < len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == 0x06:                                   # Chunk
            chunks.append((pos, length))
        pos += 9 + length
    start, length = chunks[1]
    t0, t1 = struct.unpack_from("<QQ", data, start + 9)     # message_start/end_time
    data[start + 9 + length - 1] ^= 0xFF                     # its last byte: CRC mismatch
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    result = recover_log(damaged, tmp_path / "fixed.mcap")
    full = read_log(tmp_path / "run.mcap")
    fixed = read_log(tmp_path / "fixed.mcap")
    count = lambda log: sum(len(next(iter(t.values()))) for t in log.topics.values())  # noqa
    lost = count(full) - count(fixed)                        # messages of the skipped chunk
    assert lost > 0 and result.messages_lost == lost
    record = fixed.metadata["recovery"]
    assert (record["damaged_chunks"], record["damaged_records"]) == ("1", "0")
    assert record["messages_lost"] == str(lost)
    (entry,) = json.loads(record["lost"])
    assert (entry["byte"], entry["messages"]) == (start, lost)
    assert (entry["start_s"], entry["end_s"]) == (t0 / 1e9, t1 / 1e9)


def test_inspect_says_the_logs_duration_in_seconds(tmp_path):
    info = inspect_log(write_log(tmp_path / "run.mcap"))      # steps 0..49 at 1 ms
    first, last = info.time_span_ns
    assert (last - first) == 49_000_000
    assert "duration: 0.049 s (log time 0.000 .. 0.049 s)" in format_info(info)


def test_the_messages_lost_are_the_skipped_chunks_and_the_orphans():
    """messages_lost = the damaged chunks' messages (a damaged Channel record holds none) plus
    the messages left out for want of their channel: 7 + 0 + 5 + 3 = 15; unknown (None) when
    a damaged chunk's count is."""
    damaged = (DamagedChunk(0, 1, 2, 7, "CRC mismatch"),
               DamagedChunk(100, 0, 0, 0, "CRC mismatch", kind="Channel record"),
               DamagedChunk(200, 3, 4, 5, "decompression error"))
    result = RecoverResult(source=Path("a.mcap"), out=Path("b.mcap"), messages=10,
                           source_complete=False, stop_reason=None, summary_added=True,
                           last_time_ns=4, damaged=damaged, orphaned=3)
    assert result.messages_lost == 15
    unknown = (*damaged, DamagedChunk(300, 5, 6, None, "CRC mismatch"))
    assert RecoverResult(**{**vars(result), "damaged": unknown}).messages_lost is None


def test_a_damaged_message_outside_the_chunks_is_one_message_lost(tmp_path):
    """An MCAP file written without chunks (another tool's, or mcap's ``use_chunking=False``)
    holds its messages as records of their own: a Message record too short to parse is
    skipped and counted as one lost message, a damaged Channel record as none. (Until
    2026-12-25 the Message record counted as none: messages_lost 0.)"""
    import io

    from mcap.writer import Writer

    buf = io.BytesIO()
    writer = Writer(buf, use_chunking=False)
    writer.start(profile="", library="a test")
    channel = writer.register_channel("/t", "json", writer.register_schema("s", "jsonschema",
                                                                           b"{}"))
    for i in range(5):
        writer.add_message(channel, log_time=1000 * i, data=b"{}", publish_time=1000 * i)
    writer.finish()
    data = buf.getvalue()
    pos, records = len(MAGIC), []
    while pos < len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        records.append((opcode, pos + 9 + length))
        pos += 9 + length
    after_third = [end for opcode, end in records if opcode == 0x05][2]
    short_message = struct.pack("<BQ", 0x05, 10) + bytes(10)   # 22 bytes before its data
    short_channel = struct.pack("<BQ", 0x04, 3) + bytes(3)     # id and topic cut off
    for bad, kind, lost in ((short_message, "Message record", 1),
                            (short_channel, "Channel record", 0)):
        damaged = tmp_path / "damaged.mcap"
        damaged.write_bytes(data[:after_third] + bad + data[after_third:])
        result = recover_log(damaged, tmp_path / f"fixed_{lost}.mcap")
        assert [c.kind for c in result.damaged] == [kind]
        assert result.messages == 5 and result.messages_lost == lost
