"""Shared fixtures: scenario paths and a helper to write scenario files."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless: dm_control and the renderer need no X

from pathlib import Path

import mujoco
import numpy as np
import pytest

from quad_vtol.vehicle.kinematics import euler_to_quat
from quad_vtol.vehicle.model import Handles

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(autouse=True, scope="session")
def _outside_the_checkout(tmp_path_factory):
    """Run every test from a scratch folder: MuJoCo writes its warning log MUJOCO_LOG.TXT
    into the working directory, and nothing a test does may land in the checkout (the tests
    use absolute paths: ROOT, SCENARIOS)."""
    previous = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(previous)


@pytest.fixture
def write_scenario(tmp_path):
    """Write TOML text to a file in tmp_path and return its path."""

    def write(text: str, name: str = "scenario.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


def free_joint_wrench(model: mujoco.MjModel, h: Handles, forces: np.ndarray,
                      euler: np.ndarray, height: float = 2.0
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Command rotor forces ``forces`` (N) at attitude ``euler`` (ZYX, rad), ``height`` m up,
    and read MuJoCo's generalised actuator force on the free joint: (force, world frame, N;
    torque, body frame, N m; the rotor forces MuJoCo applied, N)."""
    data = mujoco.MjData(model)
    data.qpos[h.qpos_adr + 2] = height
    data.qpos[h.qpos_adr + 3:h.qpos_adr + 7] = euler_to_quat(*(float(a) for a in euler))
    data.ctrl[h.actuators] = forces
    mujoco.mj_forward(model, data)
    qfrc = data.qfrc_actuator[h.qvel_adr:h.qvel_adr + 6]  # free joint: world force, body torque
    return qfrc[:3].copy(), qfrc[3:].copy(), data.actuator_force[h.actuators].copy()


def png_bytes(*texts: tuple[str, str], text_after_data: bool = False) -> bytes:
    """A valid 1x1 grey PNG (signature, IHDR, IDAT, IEND, each chunk with its CRC-32) with a
    ``tEXt`` chunk per (keyword, text), before the image data or, with
    ``text_after_data``, after it: a user's image or another tool's, or one stamped as
    quad_vtol's."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data)))

    header = chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0))
    text = b"".join(chunk(b"tEXt", k.encode("latin-1") + b"\0" + v.encode("latin-1"))
                    for k, v in texts)
    data = chunk(b"IDAT", zlib.compress(b"\0\x80"))
    body = data + text if text_after_data else text + data
    return b"\x89PNG\r\n\x1a\n" + header + body + chunk(b"IEND", b"")


def mp4_head(comment: str | None = "quad_vtol", *, wide_size: bool = False) -> bytes:
    """The first boxes of an MP4 as FFmpeg writes them with ``+faststart`` (ISO/IEC
    14496-12): ``ftyp``, then ``moov`` holding ``udta/meta/ilst/\\xa9cmt/data`` with
    ``comment`` (none: no ``udta``), then the start of ``mdat``; ``wide_size``: ``moov``
    with a 64-bit size (size field 1)."""
    import struct

    def box(kind: bytes, payload: bytes) -> bytes:
        return struct.pack(">I", 8 + len(payload)) + kind + payload

    ftyp = box(b"ftyp", b"isom" + struct.pack(">I", 512) + b"isomiso2avc1mp41")
    children = box(b"mvhd", bytes(100))
    if comment is not None:
        item = box(b"\xa9cmt", box(b"data", struct.pack(">II", 1, 0) + comment.encode()))
        hdlr = box(b"hdlr", bytes(8) + b"mdirappl" + bytes(9))
        children += box(b"udta", box(b"meta", bytes(4) + hdlr + box(b"ilst", item)))
    moov = (struct.pack(">I", 1) + b"moov" + struct.pack(">Q", 16 + len(children)) + children
            if wide_size else box(b"moov", children))
    return ftyp + moov + struct.pack(">I", 1000) + b"mdat" + bytes(24)
