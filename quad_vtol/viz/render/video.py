"""H.264 encoding (PyAV: FFmpeg's libx264, yuv420p, MP4 with the index at the front, so
browsers play it) in a second thread while the next frame renders, and :func:`render_video`,
which joins frames and encoder.
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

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


class VideoWriter:
    """H.264 MP4 (yuv420p) writer that encodes in a background thread.

    ``write`` hands a frame over and returns at once (blocking only when
    :data:`QUEUE_FRAMES` wait); ``close`` flushes, finishes the file and re-raises an
    encoder error.
    """

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: int,
                 crf: int = 23, preset: str = "veryfast") -> None:
        import av

        self.path = Path(path)
        codec = h264_encoder()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._container = av.open(str(self.path), mode="w", format="mp4",
                                      options={"movflags": "+faststart"})
        except (OSError, av.error.FFmpegError) as exc:
            raise RenderError(f"--out: cannot write {str(self.path)!r}: {exc}") from exc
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

    def close(self) -> None:
        """Flush the encoder and finish the file (once; later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join()
        self._container.close()
        self._raise_error()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_png(path: str | os.PathLike[str], frame: np.ndarray) -> None:
    """One RGB frame as a PNG (FFmpeg's encoder, through PyAV)."""
    import av

    with av.open(str(path), mode="w", format="image2") as container:
        stream = container.add_stream("png")
        stream.width, stream.height, stream.pix_fmt = frame.shape[1], frame.shape[0], "rgb24"
        container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode(None))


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

    Rendering runs in the calling thread (it owns the GL context), encoding in another.
    """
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
