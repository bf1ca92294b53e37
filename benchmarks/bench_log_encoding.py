"""Measure the per-message cost of run-log encodings and MCAP compression.

Simulates the logger's hot path of a 30 s run at 1 kHz: five topics per step
(state, reference, control, disturbance, tf) = 150k messages, written through
``mcap.writer.Writer.add_message`` into a real file. Options:

* ``json``: ``json.dumps`` of a dict per message (message encoding "json").
* ``pb-lib``: protobuf message objects (upb) built from the same descriptors,
  ``SerializeToString(deterministic=True)``.
* ``hand``: hand-packed protobuf wire format with one precompiled
  ``struct.Struct`` per message type (what ``quad_vtol.log`` uses).

each with chunk compression none / lz4 / zstd. Also: encode-only costs, a
chunk-size sweep for the chosen option, the full ``RunLogWriter`` message by message and
block by block (``write_periods``, what runs use), and ``read_log``. Reports medians of
``--repeats`` runs.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_log_encoding.py``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from quad_vtol.log import read_log
from quad_vtol.log.encoding import FlatEncoder, encode_frame_transform
from quad_vtol.log.schemas import (
    CONTROL_FLOAT_FIELDS,
    CONTROL_TOPIC,
    DISTURBANCE_FIELDS,
    DISTURBANCE_TOPIC,
    FLAT_SPECS,
    REFERENCE_FIELDS,
    REFERENCE_TOPIC,
    STATE_FIELDS,
    STATE_TOPIC,
    TF_TOPIC,
    flat_schema_data,
    frame_transform_schema_data,
)
from quad_vtol.log.writer import RunLogWriter

Step = tuple[int, list[float], list[float], list[float], bool, list[float],
             list[float], list[float]]
# An encoder set: per topic, a function of one step returning the payload.
Encoders = dict[str, Callable[[Step], bytes]]

TOPIC_ORDER = (STATE_TOPIC, REFERENCE_TOPIC, CONTROL_TOPIC, DISTURBANCE_TOPIC, TF_TOPIC)
COMPRESSIONS = {
    "none": CompressionType.NONE,
    "lz4": CompressionType.LZ4,
    "zstd": CompressionType.ZSTD,
}


def make_steps(n: int, seed: int = 0) -> list[Step]:
    """Plausible, non-constant signals (smooth motion plus sensor-like noise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    smooth = np.sin(np.outer(t, np.linspace(0.3, 3.0, 64)) + rng.uniform(0, 6, 64))
    noisy = smooth + 1e-3 * rng.standard_normal(smooth.shape)
    steps: list[Step] = []
    for i in range(n):
        row = noisy[i].tolist()
        q = np.array([1.0, *row[60:63]]) * 0.1
        q[0] = 1.0
        q /= np.linalg.norm(q)
        steps.append((
            round(t[i] * 1e9),
            [float(t[i]), *row[0:12]],
            row[12:22],
            row[22:43],
            bool(i % 7 == 0),
            row[43:49],
            row[49:52],
            q.tolist(),
        ))
    return steps


def hand_encoders() -> Encoders:
    s, r, c, d = (FlatEncoder(FLAT_SPECS[t]).encode for t in TOPIC_ORDER[:4])
    return {
        STATE_TOPIC: lambda st: s(st[1]),
        REFERENCE_TOPIC: lambda st: r(st[2]),
        CONTROL_TOPIC: lambda st: c(st[3], (st[4],)),
        DISTURBANCE_TOPIC: lambda st: d(st[5]),
        TF_TOPIC: lambda st: encode_frame_transform(st[0], st[6], st[7]),
    }


def _classes() -> dict[str, type]:
    pool = descriptor_pool.DescriptorPool()
    for data in [flat_schema_data(t) for t in FLAT_SPECS] + [frame_transform_schema_data()]:
        for fd in descriptor_pb2.FileDescriptorSet.FromString(data).file:
            try:
                pool.FindFileByName(fd.name)
            except KeyError:
                pool.Add(fd)
    names = {t: s.schema_name for t, s in FLAT_SPECS.items()}
    names[TF_TOPIC] = "foxglove.FrameTransform"
    return {
        t: message_factory.GetMessageClass(pool.FindMessageTypeByName(n))
        for t, n in names.items()
    }


def pb_lib_encoders() -> Encoders:
    cls = _classes()
    S, R, C, D, TF = (cls[t] for t in TOPIC_ORDER)

    def tf(st: Step) -> bytes:
        x, y, z = st[6]
        qw, qx, qy, qz = st[7]
        sec, nsec = divmod(st[0], 1_000_000_000)
        m = TF(parent_frame_id="world", child_frame_id="base_link")
        m.timestamp.seconds, m.timestamp.nanos = sec, nsec
        m.translation.x, m.translation.y, m.translation.z = x, y, z
        m.rotation.x, m.rotation.y, m.rotation.z, m.rotation.w = qx, qy, qz, qw
        return m.SerializeToString(deterministic=True)

    def pb(cls: type, fields: tuple[str, ...], values: list[float], **extra: object) -> bytes:
        msg = cls(**dict(zip(fields, values, strict=True)), **extra)
        return msg.SerializeToString(deterministic=True)

    return {
        STATE_TOPIC: lambda st: pb(S, STATE_FIELDS, st[1]),
        REFERENCE_TOPIC: lambda st: pb(R, REFERENCE_FIELDS, st[2]),
        CONTROL_TOPIC: lambda st: pb(C, CONTROL_FLOAT_FIELDS, st[3], saturated=st[4]),
        DISTURBANCE_TOPIC: lambda st: pb(D, DISTURBANCE_FIELDS, st[5]),
        TF_TOPIC: tf,
    }


def json_encoders() -> Encoders:
    dumps = json.JSONEncoder(separators=(",", ":")).encode

    def tf(st: Step) -> bytes:
        sec, nsec = divmod(st[0], 1_000_000_000)
        x, y, z = st[6]
        qw, qx, qy, qz = st[7]
        return dumps({
            "timestamp": {"sec": sec, "nsec": nsec},
            "parent_frame_id": "world", "child_frame_id": "base_link",
            "translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        }).encode()

    def js(fields: tuple[str, ...], values: list[float], **extra: object) -> bytes:
        return dumps({**dict(zip(fields, values, strict=True)), **extra}).encode()

    return {
        STATE_TOPIC: lambda st: js(STATE_FIELDS, st[1]),
        REFERENCE_TOPIC: lambda st: js(REFERENCE_FIELDS, st[2]),
        CONTROL_TOPIC: lambda st: js(CONTROL_FLOAT_FIELDS, st[3], saturated=st[4]),
        DISTURBANCE_TOPIC: lambda st: js(DISTURBANCE_FIELDS, st[5]),
        TF_TOPIC: tf,
    }


ENCODINGS: dict[str, tuple[Callable[[], Encoders], str]] = {
    "json": (json_encoders, "json"),
    "pb-lib": (pb_lib_encoders, "protobuf"),
    "hand": (hand_encoders, "protobuf"),
}


def encode_only(encoders: Encoders, steps: list[Step]) -> float:
    """Seconds to encode every message of every step."""
    fns = [encoders[t] for t in TOPIC_ORDER]
    t0 = time.perf_counter()
    for st in steps:
        for fn in fns:
            fn(st)
    return time.perf_counter() - t0


def write_mcap(
    encoders: Encoders, msg_encoding: str, steps: list[Step], path: str,
    compression: CompressionType, chunk_size: int,
) -> tuple[float, int, int]:
    """Encode + add_message + finish into ``path``: (seconds, bytes, chunks)."""
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=compression)
        w.start()
        schema_enc = "jsonschema" if msg_encoding == "json" else "protobuf"
        chans = []
        for t in TOPIC_ORDER:
            sid = w.register_schema(t, schema_enc, b"{}" if msg_encoding == "json" else
                                    (frame_transform_schema_data() if t == TF_TOPIC
                                     else flat_schema_data(t)))
            chans.append((w.register_channel(t, msg_encoding, sid), encoders[t]))
        add = w.add_message
        for st in steps:
            t_ns = st[0]
            for ch, fn in chans:
                add(ch, t_ns, fn(st), t_ns)
        w.finish()
    elapsed = time.perf_counter() - t0
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        n_chunks = len(summary.chunk_indexes) if summary else 0
    return elapsed, os.path.getsize(path), n_chunks


def run_writer(steps: list[Step], path: str, **kwargs: object) -> float:
    """Seconds for the real RunLogWriter (validation + flush checks included)."""
    t0 = time.perf_counter()
    with RunLogWriter(path, {"toml": "x = 1"}, **kwargs) as w:  # type: ignore[arg-type]
        for st in steps:
            t_ns = st[0]
            w.write_state(t_ns, st[1])
            w.write_reference(t_ns, st[2])
            w.write_control(t_ns, st[3], st[4])
            w.write_disturbance(t_ns, st[5])
            w.write_tf(t_ns, st[6], st[7])
        w.finish({"status": "completed", "metrics": {"n": len(steps)}})
    return time.perf_counter() - t0


def run_writer_blocks(steps: list[Step], path: str, block: int = 250) -> float:
    """Seconds for RunLogWriter.write_periods in blocks of ``block`` periods (what a run
    does: quad_vtol.sim.loop.write_rows every LOG_BATCH periods), arrays built beforehand."""
    t_ns = np.array([st[0] for st in steps], dtype=np.uint64)
    state = np.array([st[1] for st in steps])
    state[:, 1:4] = [st[6] for st in steps]           # /tf's translation is state's x, y, z
    reference = np.array([st[2] for st in steps])
    control = np.array([st[3] for st in steps])
    saturated = np.array([st[4] for st in steps])
    disturbance = np.array([st[5] for st in steps])
    quat = np.array([st[7] for st in steps])
    t0 = time.perf_counter()
    with RunLogWriter(path, {"toml": "x = 1"}) as w:
        for a in range(0, len(steps), block):
            b = slice(a, a + block)
            w.write_periods(t_ns[b], state[b], reference[b], control[b], saturated[b],
                            disturbance[b], quat[b])
        w.finish({"status": "completed", "metrics": {"n": len(steps)}})
    return time.perf_counter() - t0


def median(fn: Callable[[], float], repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30_000, help="1 kHz steps (30 s)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--chunk-size", type=int, default=128 * 1024)
    args = ap.parse_args()
    steps = make_steps(args.steps)
    n_msgs = len(TOPIC_ORDER) * len(steps)
    us = 1e6 / n_msgs
    print(f"{len(steps)} steps x {len(TOPIC_ORDER)} topics = {n_msgs} messages, "
          f"median of {args.repeats}\n")

    print("encode only (no MCAP), us/message:")
    built = {name: make() for name, (make, _) in ENCODINGS.items()}
    for name, enc in built.items():
        print(f"  {name:8s} {median(lambda e=enc: encode_only(e, steps), args.repeats) * us:6.2f}")
    arrays = [np.array(st[1]) for st in steps[:5000]]
    enc_state = FlatEncoder(FLAT_SPECS[STATE_TOPIC]).encode
    t_list = median(lambda: _time_each(enc_state, [st[1] for st in steps[:5000]]), args.repeats)
    t_arr = median(lambda: _time_each(enc_state, arrays), args.repeats)
    print(f"  hand /quad/state from list {t_list * 1e6 / 5000:.2f}, "
          f"from np.ndarray {t_arr * 1e6 / 5000:.2f}")

    print(f"\nencode + Writer.add_message + finish, chunk {args.chunk_size} B:")
    print(f"  {'encoding':8s} {'compr':5s} {'us/msg':>7s} {'file MB':>8s} {'chunks':>6s}")
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.mcap")
        for name, (_, msg_enc) in ENCODINGS.items():
            for cname, ctype in COMPRESSIONS.items():
                res = [write_mcap(built[name], msg_enc, steps, path, ctype, args.chunk_size)
                       for _ in range(args.repeats)]
                t = statistics.median(r[0] for r in res)
                print(f"  {name:8s} {cname:5s} {t * us:7.2f} {res[0][1] / 1e6:8.2f} "
                      f"{res[0][2]:6d}")

        print("\nchunk-size sweep, hand + zstd:")
        print(f"  {'chunk B':>8s} {'us/msg':>7s} {'file MB':>8s} {'chunks':>6s} "
              f"{'sim s/chunk':>11s}")
        for chunk in (32 * 1024, 64 * 1024, 128 * 1024, 256 * 1024, 1024 * 1024):
            res = [write_mcap(built["hand"], "protobuf", steps, path,
                              CompressionType.ZSTD, chunk) for _ in range(args.repeats)]
            t = statistics.median(r[0] for r in res)
            sim_s = len(steps) * 1e-3 / max(res[0][2], 1)
            print(f"  {chunk:8d} {t * us:7.2f} {res[0][1] / 1e6:8.2f} {res[0][2]:6d} "
                  f"{sim_s:11.3f}")

        print("\nRunLogWriter end to end (defaults), and read_log:")
        t_w = median(lambda: run_writer(steps, path), args.repeats)
        size = os.path.getsize(path)
        t_r = median(lambda: _time(lambda: read_log(path)), args.repeats)
        print(f"  write {t_w * us:.2f} us/msg ({t_w:.2f} s, {size / 1e6:.2f} MB); "
              f"read_log {t_r * us:.2f} us/msg ({t_r:.2f} s)")
        t_b = median(lambda: run_writer_blocks(steps, path), args.repeats)
        print(f"  write_periods, blocks of 250 periods: {t_b * us:.2f} us/msg "
              f"({t_b * 1e6 / len(steps):.2f} us/period, {t_b:.2f} s, "
              f"{os.path.getsize(path) / 1e6:.2f} MB)")


def _time(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _time_each(fn: Callable[[list[float]], bytes], items: list) -> float:
    t0 = time.perf_counter()
    for it in items:
        fn(it)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
