"""A video quad_vtol encoded is told from a user's by the comment in its MP4 index
(``viz.render.video.is_own_mp4``): what ``render`` replaces at ``--out``."""

from __future__ import annotations

import numpy as np

from quad_vtol.viz.render.video import MP4_HEAD_BYTES, VideoWriter, is_own_mp4

from ..conftest import mp4_head


def _encode(path, ours: bool) -> bytes:
    """The first bytes of a 20-frame 64x48 video: encoded by quad_vtol's VideoWriter, or
    (not ``ours``) by PyAV alone, as another program would write one."""
    if ours:
        writer = VideoWriter(path, 64, 48, 10)
        with writer:
            for i in range(20):
                writer.write(np.full((48, 64, 3), 10 * i, np.uint8))
    else:
        import av

        with av.open(str(path), mode="w", format="mp4",
                     options={"movflags": "+faststart"}) as container:
            stream = container.add_stream("libx264", rate=10)
            stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
            for i in range(20):
                frame = av.VideoFrame.from_ndarray(np.full((48, 64, 3), 10 * i, np.uint8),
                                                   format="rgb24")
                container.mux(stream.encode(frame))
            container.mux(stream.encode(None))
    with open(path, "rb") as file:
        return file.read(MP4_HEAD_BYTES)


def test_a_video_the_writer_encodes_is_quad_vtols_and_another_programs_is_not(tmp_path):
    assert is_own_mp4(_encode(tmp_path / "ours.mp4", True))
    assert not is_own_mp4(_encode(tmp_path / "theirs.mp4", False))


def test_the_comment_counts_only_at_its_place_in_the_index():
    assert is_own_mp4(mp4_head())
    assert is_own_mp4(mp4_head(wide_size=True))                 # a 64-bit moov size
    assert not is_own_mp4(mp4_head(None))                       # no metadata: a user's
    assert not is_own_mp4(mp4_head("quad_vtol, edited"))        # the whole text, exactly
    assert not is_own_mp4(mp4_head("my holiday"))
    assert not is_own_mp4(mp4_head()[4:])                       # no ftyp box first
    head = mp4_head()
    assert not is_own_mp4(head[:head.index(b"quad_vtol") + 4])  # the index cut off
    assert not is_own_mp4(head.replace(b"\xa9cmt", b"\xa9nam"))  # the title, not the comment
    assert not is_own_mp4(b"")
