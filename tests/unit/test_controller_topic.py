"""The controller's internals topic ``/quad/controller/KIND`` of the run log (issue 12, item 3):
written from a spec built at run time, read back from the file's own schema, the same bytes
from the block writer as from the per-message one; a log without it reads as before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_protobuf.decoder import DecoderFactory

from quad_vtol.log import (
    CONTROL_FLOAT_FIELDS,
    DISTURBANCE_FIELDS,
    REFERENCE_FIELDS,
    STATE_FIELDS,
    TOPICS,
    LogError,
    RunLogWriter,
    read_log,
)
from quad_vtol.log.fields import CONTROLLER_TOPIC_PREFIX, controller_topic
from quad_vtol.log.inspect import format_info, inspect_log
from quad_vtol.log.schemas import (
    controller_message_name,
    controller_spec,
    flat_schema_data,
    flat_spec_from_schema,
)

INTSM = ("s_phi", "s_theta", "s_psi", "dhat_phi", "dhat_theta", "dhat_psi")
N = 40


def periods(n: int = N, n_internals: int = len(INTSM), seed: int = 0) -> dict[str, np.ndarray]:
    """Synthetic, distinct values for ``n`` control periods (1 kHz)."""
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=(n, 4))
    return {
        "t_ns": np.arange(n, dtype=np.uint64) * np.uint64(1_000_000),
        "state": rng.normal(size=(n, len(STATE_FIELDS))),
        "reference": rng.normal(size=(n, len(REFERENCE_FIELDS))),
        "control": rng.normal(size=(n, len(CONTROL_FLOAT_FIELDS))),
        "saturated": rng.random(n) < 0.5,
        "disturbance": rng.normal(size=(n, len(DISTURBANCE_FIELDS))),
        "quat_wxyz": quat / np.linalg.norm(quat, axis=1, keepdims=True),
        "internals": rng.normal(size=(n, n_internals)) * 10.0 ** rng.integers(-3, 3, n_internals),
    }


def write_block(w: RunLogWriter, p: dict[str, np.ndarray], rows: slice = slice(None),
                internals: bool = True) -> None:
    w.write_periods(p["t_ns"][rows], p["state"][rows], p["reference"][rows], p["control"][rows],
                    p["saturated"][rows], p["disturbance"][rows], p["quat_wxyz"][rows],
                    internals=p["internals"][rows] if internals else None)


def write(path: Path, p: dict[str, np.ndarray], controller: tuple[str, tuple[str, ...]] | None,
          **kwargs: object) -> Path:
    with RunLogWriter(path, {}, controller=controller, **kwargs) as w:  # type: ignore[arg-type]
        write_block(w, p, internals=controller is not None and bool(controller[1]))
        w.finish({"status": "completed"})
    return path


def test_internals_round_trip(tmp_path: Path) -> None:
    p = periods()
    log = read_log(write(tmp_path / "run.mcap", p, ("intsm", INTSM)))
    assert log.controller_topic == "/quad/controller/intsm" == controller_topic("intsm")
    assert list(log.topics) == [*TOPICS, "/quad/controller/intsm"]
    cols = log.topics["/quad/controller/intsm"]
    assert list(cols) == ["log_time_ns", *INTSM]
    np.testing.assert_array_equal(np.column_stack([cols[f] for f in INTSM]), p["internals"])
    assert all(cols[f].dtype == np.float64 for f in INTSM)
    np.testing.assert_array_equal(cols["log_time_ns"], p["t_ns"].astype(np.int64))
    assert "s_phi" not in log.topics["/quad/control"]
    np.testing.assert_array_equal(
        np.column_stack([log.topics["/quad/control"][f] for f in CONTROL_FLOAT_FIELDS]),
        p["control"])
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == 6 * N + 1
        decoded = [m for _, c, _, m in reader.iter_decoded_messages(
            topics=["/quad/controller/intsm"])]
    assert [[getattr(m, f) for f in INTSM] for m in decoded] == p["internals"].tolist()


def _messages(path: Path) -> list[tuple[str, int, int, bytes]]:
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.publish_time, m.data)
                for _, c, m in make_reader(f, validate_crcs=True).iter_messages(
                    log_time_order=False)]


def test_block_bytes_equal_per_message_bytes(tmp_path: Path) -> None:
    """write_periods gives the very records, in the same order, as the six per-message calls
    per period (the controller's after /quad/control), over several blocks and chunks."""
    p = periods()
    one_by_one, blocks = tmp_path / "messages.mcap", tmp_path / "blocks.mcap"
    controller = ("intsm", INTSM)
    with RunLogWriter(one_by_one, {}, controller=controller, chunk_size=2048) as w:
        for k in range(N):
            t = int(p["t_ns"][k])
            w.write_state(t, p["state"][k])
            w.write_reference(t, p["reference"][k])
            w.write_control(t, p["control"][k], bool(p["saturated"][k]))
            w.write_internals(t, p["internals"][k])
            w.write_disturbance(t, p["disturbance"][k])
            w.write_tf(t, p["state"][k, 1:4], p["quat_wxyz"][k])
        w.finish({"status": "completed"})
    with RunLogWriter(blocks, {}, controller=controller, chunk_size=2048) as w:
        for rows in (slice(0, 3), slice(3, 25), slice(25, 25), slice(25, N)):
            write_block(w, p, rows)
        w.finish({"status": "completed"})
    a, b = _messages(one_by_one), _messages(blocks)
    assert len(a) == 6 * N + 1 and a == b
    assert [m[0] for m in a[:6]] == ["/quad/state", "/quad/reference", "/quad/control",
                                     "/quad/controller/intsm", "/quad/disturbance", "/tf"]


@pytest.mark.parametrize(("kind", "message"), [
    ("intsm", "Intsm"), ("my-ctrl.v2", "My_ctrl_v2"), ("3d ctrl/x", "K3d_ctrl_x"),
    ("régulateur", "R_gulateur"), ("_x", "_x"),
])
def test_odd_kind_names_give_a_valid_schema(tmp_path: Path, kind: str, message: str) -> None:
    assert controller_message_name(kind) == message
    spec = controller_spec(kind, ("e_R_x", "integral_z"))
    assert spec.topic == CONTROLLER_TOPIC_PREFIX + kind
    assert spec.schema_name == f"quad_vtol.controller.{message}"
    pool = descriptor_pool.DescriptorPool()
    [fd] = descriptor_pb2.FileDescriptorSet.FromString(flat_schema_data(spec)).file
    pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(spec.schema_name))
    assert [f.name for f in cls.DESCRIPTOR.fields] == ["e_R_x", "integral_z"]
    p = periods(n=5, n_internals=2)
    log = read_log(write(tmp_path / "odd.mcap", p, (kind, spec.double_fields)))
    assert log.controller_topic == spec.topic
    np.testing.assert_array_equal(log.topics[spec.topic]["integral_z"], p["internals"][:, 1])
    with open(tmp_path / "odd.mcap", "rb") as f:  # the plain reader and decoder read it too
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        [first, *_] = [m for *_, m in reader.iter_decoded_messages(topics=[spec.topic])]
    assert first.e_R_x == p["internals"][0, 0]


@pytest.mark.parametrize(("fields", "match"), [
    ((), "no internal fields"),
    (("s phi",), "not a protobuf identifier"),
    (("1s",), "not a protobuf identifier"),
    (("s_phi", "s_phi"), "clash"),
    (("e_r", "eR"), "clash"),
])
def test_bad_internal_field_names(tmp_path: Path, fields: tuple[str, ...], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        controller_spec("pid", fields)
    if fields:
        with pytest.raises(ValueError, match=match):
            RunLogWriter(tmp_path / "bad.mcap", {}, controller=("pid", fields))
        assert not list(tmp_path.iterdir())  # nothing left behind
    with pytest.raises(ValueError, match="empty"):
        controller_spec("", ("a",))


def test_a_log_without_a_controller_topic_reads_as_before(tmp_path: Path) -> None:
    p = periods()
    for name, controller in (("none.mcap", None), ("empty.mcap", ("pid", ()))):
        log = read_log(write(tmp_path / name, p, controller))
        assert log.controller_topic is None
        assert list(log.topics) == list(TOPICS)
        assert list(log.topics["/quad/control"]) == ["log_time_ns", *CONTROL_FLOAT_FIELDS,
                                                     "saturated"]
        with open(tmp_path / name, "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count == 5 * N + 1
    assert (tmp_path / "none.mcap").read_bytes() == (tmp_path / "empty.mcap").read_bytes()


def test_internals_must_match_the_writer(tmp_path: Path) -> None:
    p = periods(n=4)
    with RunLogWriter(tmp_path / "a.mcap", {}, controller=("intsm", INTSM)) as w:
        with pytest.raises(ValueError, match="needs its internals"):
            write_block(w, p, internals=False)
        with pytest.raises(ValueError, match="shape"):
            w.write_periods(p["t_ns"], p["state"], p["reference"], p["control"],
                            p["saturated"], p["disturbance"], p["quat_wxyz"],
                            internals=p["internals"][:, :5])
        with pytest.raises(ValueError, match="takes 6 values"):
            w.write_internals(0, [0.0] * 4)
        w.finish({"status": "completed"})
    assert read_log(tmp_path / "a.mcap").topics["/quad/controller/intsm"]["s_phi"].size == 0
    with RunLogWriter(tmp_path / "b.mcap", {}) as w:
        with pytest.raises(ValueError, match="no controller topic"):
            write_block(w, p)
        with pytest.raises(LogError, match="no controller topic"):
            w.write_internals(0, [0.0])
        w.finish({"status": "completed"})


def test_reader_takes_a_controller_schema_from_another_writer(tmp_path: Path) -> None:
    """A controller topic that is not laid out as ours (another writer: an int and a bool
    field, numbers with a gap, zeros omitted) decodes through its own schema."""
    fdp = descriptor_pb2.FieldDescriptorProto
    msg = descriptor_pb2.DescriptorProto(name="Theirs", field=[
        fdp(name="gain", number=3, label=fdp.LABEL_OPTIONAL, type=fdp.TYPE_DOUBLE),
        fdp(name="mode", number=1, label=fdp.LABEL_OPTIONAL, type=fdp.TYPE_INT32),
        fdp(name="armed", number=7, label=fdp.LABEL_OPTIONAL, type=fdp.TYPE_BOOL),
        fdp(name="label", number=8, label=fdp.LABEL_OPTIONAL, type=fdp.TYPE_STRING),
    ])
    fd = descriptor_pb2.FileDescriptorProto(name="x/Theirs.proto", package="x",
                                            syntax="proto3", message_type=[msg])
    data = descriptor_pb2.FileDescriptorSet(file=[fd]).SerializeToString()
    assert flat_spec_from_schema("/quad/controller/theirs", "x.Theirs", data) is None
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("x.Theirs"))
    path = tmp_path / "theirs.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        channel = w.register_channel("/quad/controller/theirs", "protobuf",
                                     w.register_schema("x.Theirs", "protobuf", data))
        for i in range(3):
            payload = cls(gain=0.5 * i, mode=i, armed=i == 1, label="z").SerializeToString()
            w.add_message(channel, i, payload, i)
        w.finish()
    log = read_log(path)
    assert log.controller_topic == "/quad/controller/theirs"
    cols = log.topics["/quad/controller/theirs"]
    assert list(cols) == ["log_time_ns", "gain", "mode", "armed"]
    assert cols["gain"].tolist() == [0.0, 0.5, 1.0]
    assert cols["mode"].tolist() == [0.0, 1.0, 2.0]
    assert cols["armed"].tolist() == [False, True, False]
    assert log.topics["/quad/state"]["t"].size == 0


def test_inspect_shows_the_controller(tmp_path: Path) -> None:
    toml = ('name = "hover"\n[controller]\nkind = "intsm"\nswitching = "sgn"\n'
            'ks = [0.5, 0.5, 0.1]\n')
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, {"name": "hover", "overrides": "[]", "toml": toml},
                      controller=("intsm", INTSM)) as w:
        write_block(w, periods(n=3))
        w.finish({"status": "completed"})
    info = inspect_log(path)
    [topic] = info.controller_topics
    assert (topic.topic, topic.count, topic.fields) == ("/quad/controller/intsm", 3, INTSM)
    text = format_info(info)
    assert "scenario: hover" in text and "overrides: none" in text
    assert "controller: intsm (switching = sgn, ks = [0.5, 0.5, 0.1])" in text
    assert "controller gains: switching = sgn, ks = [0.5, 0.5, 0.1]" in text
    assert ("controller topic: /quad/controller/intsm (quad_vtol.controller.Intsm): "
            + ", ".join(INTSM)) in text


def test_sliding_and_estimate_reads_the_controller_topic(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from quad_vtol.viz import plots

    p = periods(n=20)
    intsm = read_log(write(tmp_path / "intsm.mcap", p, ("intsm", INTSM)))
    fig = plots.sliding_and_estimate(intsm)
    assert fig is not None
    s_ax, d_ax = fig.axes[:2]
    np.testing.assert_array_equal(d_ax.lines[0].get_ydata(), p["internals"][:, 3])
    np.testing.assert_allclose(d_ax.lines[0].get_xdata(), np.arange(20) * 1e-3)
    np.testing.assert_array_equal(s_ax.lines[2].get_ydata(), p["internals"][:, 2])
    p3 = periods(n=20, n_internals=3)
    smc = read_log(write(tmp_path / "smc.mcap", p3, ("smc", INTSM[:3])))
    fig = plots.sliding_and_estimate(smc)
    assert fig is not None and len(fig.axes) == 1
    for name, controller in (("pid.mcap", ("pid", ("i_x", "i_y", "i_z"))), ("none.mcap", None)):
        log = read_log(write(tmp_path / name, p3, controller))
        assert plots.sliding_and_estimate(log) is None
    written = plots.plot_log(log, tmp_path / "figs")
    assert [path.name for path in written] == [
        name for name in plots.FIGURES if name != "sliding_and_estimate.png"]
