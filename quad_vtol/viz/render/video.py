"""H.264 encoding (PyAV: FFmpeg's libx264, yuv420p, MP4 with the index at the front, so
browsers play it) in a second thread while the next frame renders, and :func:`render_video`,
which joins frames and encoder.
"""

from __future__ import annotations

import contextlib
import io
import os
import queue
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from quad_vtol.paths import (
    PNG_METADATA,
    PNG_OUTPUT,
    Replaceable,
    check_output_file,
    create_exclusive,
    interrupted_path,
    rename_no_clobber,
    write_bytes_whole,
)
from quad_vtol.signals import signals_deferred

from .gl import RenderError
from .options import VideoOptions
from .scene import render_frames
from .sources import Source

#: H.264 encoders tried in this order (PyAV's wheels ship libx264).
H264_ENCODERS = ("libx264", "libopenh264")
#: Frames waiting for the encoder thread (bounds memory: 8 x 0.9 MB at 640x480).
QUEUE_FRAMES = 8


def h264_encoder() -> str:
    """The first H.264 encoder of :data:`H264_ENCODERS` that this FFmpeg build has."""
    import av

    for name in H264_ENCODERS:
        try:
            av.codec.Codec(name, "w")
        except Exception:  # av.codec.codec.UnknownCodecError
            continue
        return name
    raise RenderError(f"this PyAV build has no H.264 encoder (tried {', '.join(H264_ENCODERS)}): "
                      "pip install --force-reinstall av (PyPI wheels ship libx264)")


#: The comment every video quad_vtol encodes carries (FFmpeg's ``comment`` metadata: the
#: MP4's ``moov/udta/meta/ilst/\\xa9cmt`` item): how a render tells its own earlier video
#: from a user's of the same name.
MP4_COMMENT = "quad_vtol"
#: Bytes of an existing MP4 read to find the comment. With the index at the front
#: (``+faststart``) it ends the ``moov`` box right after the 32-byte ``ftyp``, ~12-16 bytes
#: of index per frame in: 1 MiB holds a video of about 35 minutes at 30 fps; one whose
#: comment lies further in is refused, not replaced.
MP4_HEAD_BYTES = 1 << 20
#: The boxes from the file's top level down to the comment's text, and the bytes each box
#: holds before its children: ``meta`` is a full box (version and flags), ``data`` starts
#: with its value type and locale (ISO/IEC 14496-12; Apple's metadata item list).
_COMMENT_PATH = (b"moov", b"udta", b"meta", b"ilst", b"\xa9cmt", b"data")
_BOX_PREAMBLE = {b"meta": 4, b"data": 8}


def _boxes(data: bytes, start: int, end: int) -> Iterator[tuple[bytes, int, int]]:
    """(type, first payload byte, end of payload) of each ISO base media box in
    ``data[start:end]`` (4-byte big-endian size, 4-byte type; size 1: a 64-bit size
    follows; size 0: to the end), a payload cut off at ``end`` ending there."""
    at = start
    while at + 8 <= end:
        size, header = int.from_bytes(data[at:at + 4], "big"), 8
        if size == 1:
            if at + 16 > end:
                return
            size, header = int.from_bytes(data[at + 8:at + 16], "big"), 16
        elif size == 0:
            size = end - at
        if size < header:
            return
        yield data[at + 4:at + 8], at + header, min(at + size, end)
        at += size


def _has_comment(data: bytes, start: int, end: int, depth: int = 0) -> bool:
    """Whether the boxes of ``data[start:end]`` hold :data:`MP4_COMMENT` at
    ``_COMMENT_PATH[depth:]``."""
    for kind, first, last in _boxes(data, start, end):
        if kind != _COMMENT_PATH[depth]:
            continue
        first += _BOX_PREAMBLE.get(kind, 0)
        if depth + 1 == len(_COMMENT_PATH):
            if data[first:last] == MP4_COMMENT.encode():
                return True
        elif _has_comment(data, first, last, depth + 1):
            return True
    return False


def is_own_mp4(head: bytes) -> bool:
    """Whether ``head`` (a file's first :data:`MP4_HEAD_BYTES`) opens an MP4 that quad_vtol
    encoded: an ``ftyp`` box first, then, at the top level, a ``moov`` box whose metadata
    item list holds the comment :data:`MP4_COMMENT`."""
    return head[4:8] == b"ftyp" and _has_comment(head, 0, len(head))


#: What a render may replace at its output: an MP4 that quad_vtol encoded (:func:`is_own_mp4`;
#: an empty file too; anything else, a user's video of that name included, is refused,
#: :func:`quad_vtol.paths.check_output_file`).
MP4_OUTPUT = Replaceable("an MP4 video quad_vtol encoded", is_own_mp4, MP4_HEAD_BYTES)



class RenderInterruptedError(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during :func:`render_video` (the frames so far are kept) or during
    the flight it replays (:func:`~quad_vtol.viz.render.sources.simulate`: none).

    Attributes:
        path: the finished, playable video of the frames so far
            (``<stem>.interrupted<suffix>``), or None when no frame was written.
        frames: frames in it.
    """

    def __init__(self, path: Path | None, frames: int) -> None:
        super().__init__(f"interrupted after {frames} frames")
        self.path, self.frames = path, frames


class VideoWriter:
    """H.264 MP4 (yuv420p) writer that encodes in a background thread.

    ``write`` hands a frame over and returns at once (blocking only when
    :data:`QUEUE_FRAMES` wait); ``close`` flushes, finishes the file and re-raises an
    encoder error.

    The video is written to ``<path>.<random>.partial`` (:attr:`partial`, created exclusively
    in the folder of ``path``, whose missing folders are made) and only :meth:`commit` renames
    it over ``path``, so an earlier video at ``path`` is intact until the new one is finished.
    As a context manager: a normal exit commits; Ctrl-C (KeyboardInterrupt, SIGTERM in the
    CLI) finishes the frames so far and keeps them (:meth:`keep_interrupted`); any other
    exception deletes the partial file.
    """

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: int,
                 crf: int = 23, preset: str = "veryfast") -> None:
        import av

        self.path = Path(path)
        codec = h264_encoder()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, self.partial = create_exclusive(self.path.parent, self.path.name + ".",
                                                ".partial")
            os.close(fd)  # FFmpeg opens it by name: +faststart reopens the file to move the index
        except OSError as exc:
            raise RenderError(f"--out: cannot write {str(self.path)!r}: {exc}") from exc
        try:
            self._container = av.open(str(self.partial), mode="w", format="mp4",
                                      options={"movflags": "+faststart"})
        except (OSError, av.error.FFmpegError) as exc:
            self.partial.unlink(missing_ok=True)
            raise RenderError(f"--out: cannot write {str(self.path)!r}: {exc}") from exc
        self._container.metadata["comment"] = MP4_COMMENT   # what a later render replaces
        self.frames = 0
        stream = self._container.add_stream(codec, rate=Fraction(fps))
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        if codec == "libx264":
            stream.options = {"preset": preset, "crf": str(crf)}
        self._stream = stream
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=QUEUE_FRAMES)
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._encode, name="video-encoder", daemon=True)
        self._thread.start()

    def _encode(self) -> None:
        import av

        try:
            while (frame := self._queue.get()) is not None:
                video_frame = av.VideoFrame.from_ndarray(frame, format="rgb24")
                self._container.mux(self._stream.encode(video_frame))
            self._container.mux(self._stream.encode(None))
        except BaseException as exc:  # re-raised by write() or close()
            self._error = exc
            while self._queue.get() is not None:  # let the producer finish
                pass

    def _raise_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise RenderError(f"encoding {str(self.path)!r} failed: {error}") from error

    def write(self, frame: np.ndarray) -> None:
        """Queue one (height, width, 3) uint8 RGB frame."""
        self._raise_error()
        self._queue.put(frame)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and finish the file (once; later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join()
        self._container.close()
        self._raise_error()

    def commit(self) -> Path:
        """Finish the file and rename it over :attr:`path` (atomic); returns the path.

        Done with SIGINT and SIGTERM held (:func:`~quad_vtol.signals.signals_deferred`): the
        encoder's last frames take a moment, and a signal then used to throw the whole
        finished video away; one that arrives acts once the video has its name."""
        with signals_deferred():
            try:
                self.close()
            except BaseException:
                self.discard()
                raise
            os.replace(self.partial, self.path)
        return self.path

    def keep_interrupted(self) -> Path | None:
        """Finish the frames so far as a playable file at :func:`interrupted_path` (never over
        an existing file); None, and nothing kept, when no frame was written. A second
        signal while it finishes waits until it is done (as in :meth:`commit`)."""
        with signals_deferred():
            try:
                self.close()
            except Exception:
                self.discard()
                return None
            if self.frames == 0:
                self.discard()
                return None
            return rename_no_clobber(self.partial, interrupted_path(self.path))

    def discard(self) -> None:
        """Close (errors ignored) and delete the partial file; :attr:`path` is untouched."""
        with contextlib.suppress(Exception):
            self.close()
        self.partial.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: object) -> None:
        if exc is None:
            self.commit()
        elif isinstance(exc, KeyboardInterrupt) and not isinstance(exc, RenderInterruptedError):
            raise RenderInterruptedError(self.keep_interrupted(), self.frames) from None
        else:
            self.discard()


def write_png(path: str | os.PathLike[str], frame: np.ndarray) -> Path:
    """One (height, width, 3) uint8 RGB frame as a PNG at ``path``, stamped as quad_vtol's
    (``paths.PNG_METADATA``, as the plots are) and written whole; returns the path.

    Raises:
        ScenarioError: ``path`` holds a file that is not a PNG quad_vtol wrote (a user's
            file, or image, at that name: never replaced), or cannot be written.
    """
    from matplotlib import image

    out = check_output_file(path, option="path", replaces=PNG_OUTPUT)
    buffer = io.BytesIO()
    image.imsave(buffer, np.ascontiguousarray(frame), format="png", metadata=PNG_METADATA)
    write_bytes_whole(out, buffer.getvalue())
    return out


@dataclass(frozen=True)
class VideoStats:
    """What :func:`render_video` wrote: frames, video duration (s), frame size, encoder."""

    path: Path
    frames: int
    duration_s: float
    width: int
    height: int
    codec: str


def render_video(source: Source, out: str | os.PathLike[str], options: VideoOptions,
                 progress: Callable[[int], None] | None = None) -> VideoStats:
    """Render ``source`` into an H.264 MP4 at ``out``; ``progress(frames_done)`` per frame.

    Rendering runs in the calling thread (it owns the GL context), encoding in another. The
    video is renamed over ``out`` only when finished (:class:`VideoWriter`).

    Raises:
        RenderInterruptedError: Ctrl-C (or SIGTERM turned into KeyboardInterrupt): the frames
            so far are in its ``path``, ``out`` is untouched.
        RenderError: a bad camera, no GL, an unwritable output, an encoder error.
        ScenarioError: ``out`` holds a file that is not a video quad_vtol encoded (a user's
            file, never replaced), or is the log ``source`` was read from.
    """
    check_output_file(out, option="out", replaces=MP4_OUTPUT,
                      inputs=[source.path] if source.path is not None else [])
    frames = render_frames(source.model, source.handles, source.recording, options)
    first = next(frames)  # camera and GL errors surface before the output file is created
    count = 0
    with VideoWriter(out, options.width, options.height, options.fps, options.crf) as writer:
        for frame in _chain(first, frames):
            writer.write(frame)
            count += 1
            if progress is not None:
                progress(count)
    return VideoStats(Path(out), count, count / options.fps, options.width, options.height,
                      h264_encoder())


def _chain(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    yield from rest
