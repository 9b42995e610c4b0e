"""A rerun recording written through Python file I/O into an output path (see io.py).

rerun's own file sink (`RecordingStream.save`) waits forever when a write fails (a full
disk, a file-size limit); here rerun encodes into memory and Python writes the bytes, so a
failed write is an OSError naming the file and the command stops with a message."""

from __future__ import annotations

import rerun as rr

from ...interrupts import held
from ..io import atomic_path


class RrdFile:
    """`with RrdFile(path, app_id, blueprint) as rec:` log into `rec`; the bytes are written
    when the block ends (to the output transaction's temporary when one is open)."""

    def __init__(self, path, app_id: str, default_blueprint=None, recording_id: str | None = None):
        self.path, self.app_id, self.blueprint, self.recording_id = path, app_id, default_blueprint, recording_id
        self.size = 0

    def __enter__(self) -> rr.RecordingStream:
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        try:
            # an interrupt inside rerun's constructor leaves a half-made stream whose __del__
            # fails at exit: hold SIGINT/SIGTERM back until the stream exists
            with held():
                self._stream_cm = rr.RecordingStream(self.app_id, recording_id=self.recording_id)
                self.rec = self._stream_cm.__enter__()
                self._bytes = rr.binary_stream(recording=self.rec)
            if self.blueprint is not None:
                self.rec.send_blueprint(self.blueprint, make_active=False, make_default=True)
        except BaseException as e:
            self._atomic.__exit__(type(e), e, e.__traceback__)
            raise
        return self.rec

    def __exit__(self, kind, value, tb):
        try:
            if kind is None:
                data = self._bytes.read(flush=True) or b""
                self._stream_cm.__exit__(None, None, None)
                with open(self._tmp, "wb") as fh:
                    fh.write(data)
                self.size = len(data)
            else:
                self._stream_cm.__exit__(kind, value, tb)
        except BaseException as e:
            self._atomic.__exit__(type(e), e, e.__traceback__)
            raise
        self._atomic.__exit__(kind, value, tb)
        return False
