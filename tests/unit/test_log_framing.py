"""What other tools rely on in a log: the MCAP framing (the footer's summary CRC, the summary
offsets, the chunks' message indexes) and the one clock, log_time = round(sim_time * 1e9) ns."""

from __future__ import annotations

import struct
import zlib

import numpy as np

from quad_vtol.log import sim_time_to_ns

from .test_log import write_log

MAGIC = b"\x89MCAP0\r\n"


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start, end) of every top-level record, walked by the MCAP framing:
    opcode u8, length u64 little-endian, body; the file ends with the magic."""
    out, pos = [], len(MAGIC)
    while pos < len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((opcode, pos, pos + 9 + length))
        pos += 9 + length
    assert pos == len(data) - len(MAGIC) and data.endswith(MAGIC)
    return out


def test_the_footer_crc_and_the_summary_offsets_follow_the_mcap_spec(tmp_path):
    data = write_log(tmp_path / "run.mcap").read_bytes()
    records = _records(data)
    footer_op, footer_start, _ = records[-1]
    assert footer_op == 0x02
    summary_start, offset_start, crc = struct.unpack_from("<QQI", data, footer_start + 9)
    # spec: CRC32 of the summary section through the footer's summary_offset_start field
    assert crc == zlib.crc32(data[summary_start:footer_start + 9 + 16])
    starts = {start: (opcode, end) for opcode, start, end in records}
    offsets = [r for r in records if r[1] >= offset_start and r[0] == 0x0E]
    assert offsets                                          # the file has summary offsets
    for _, start, _ in offsets:
        group_opcode, group_start, group_length = struct.unpack_from("<BQQ", data, start + 9)
        # the group is whole records, every one of group_opcode, from group_start on
        pos, end = group_start, group_start + group_length
        assert pos >= summary_start and end <= offset_start
        while pos < end:
            opcode, record_end = starts[pos]
            assert opcode == group_opcode
            pos = record_end
        assert pos == end


def test_every_message_index_entry_points_at_its_message_in_the_chunk(tmp_path):
    """Indexed readers (Foxglove's) find a chunk's messages by its MessageIndex offsets:
    several write_periods blocks into one chunk must keep them exact."""
    import numpy as np
    import zstandard
    from mcap.records import Chunk, MessageIndex
    from mcap.stream_reader import StreamReader

    from quad_vtol.log import RunLogWriter

    from .test_log import METADATA, SUMMARY, step_values, write_block

    steps = [step_values(i) for i in range(50)]
    for v in steps:
        v["pos"] = v["state"][1:4]
    path = tmp_path / "blocks.mcap"
    with RunLogWriter(path, METADATA, chunk_size=1 << 20) as w:   # one chunk, 3 blocks
        for start, stop in ((0, 7), (7, 30), (30, 50)):
            write_block(w, steps[start:stop])
        w.finish(SUMMARY)
    checked, messages = 0, {}
    with open(path, "rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                data = record.data if record.compression == "" else (
                    zstandard.ZstdDecompressor().decompress(
                        record.data, max_output_size=record.uncompressed_size))
                messages, pos = {}, 0
                while pos < len(data):
                    opcode, length = np.frombuffer(data, "<u1", 1, pos)[0], int(
                        np.frombuffer(data, "<u8", 1, pos + 1)[0])
                    if opcode == 0x05:        # Message: channel u16, sequence u32, log_time
                        channel = int(np.frombuffer(data, "<u2", 1, pos + 9)[0])
                        log_time = int(np.frombuffer(data, "<u8", 1, pos + 15)[0])
                        messages[pos] = (channel, log_time)
                    pos += 9 + length
            elif isinstance(record, MessageIndex):
                for log_time, offset in record.records:
                    assert messages[offset] == (record.channel_id, log_time)
                    checked += 1
    assert checked == len(messages) == 5 * 50 + 1          # + the /run/summary message


def test_log_time_is_sim_time_in_ns_rounded_to_nearest():
    t = 1025 * 0.001                      # period 1025 at 1 kHz: 1024999999.9999999 ns
    assert t * 1e9 < 1_025_000_000
    assert sim_time_to_ns(t) == 1_025_000_000
    times = np.arange(5000) * 0.001
    assert [sim_time_to_ns(float(x)) for x in times] == np.rint(times * 1e9).astype(
        np.int64).tolist()                # the vectorised rule the run loop uses
