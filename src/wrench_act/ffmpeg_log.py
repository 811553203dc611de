"""FFmpeg's own console logging, kept to warnings and errors while wrench_act writes datasets.

LeRobot's video encoder hands logging back to FFmpeg's default callback after every file
(`av.logging.restore_default_callback()`), whose threshold is FFmpeg's global level, INFO by default. With
H.264 every episode then prints x264's settings and the MP4 muxer's passes, a dozen lines per camera. The
threshold is one global in PyAV's bundled libavutil; raising it to WARNING leaves real problems visible.
"""

import ctypes
from pathlib import Path

AV_LOG_WARNING = 24  # libavutil/log.h


def quiet_ffmpeg_info() -> bool:
    """Set the FFmpeg library that PyAV loaded to log warnings and errors only; True when it was found."""
    import av

    libs = Path(av.__file__).resolve().parent.parent / "av.libs"
    avutil = sorted(libs.glob("libavutil-*.so*"))
    if not avutil:
        return False  # a PyAV built against system FFmpeg: leave its logging as it is
    ctypes.CDLL(str(avutil[0])).av_log_set_level(AV_LOG_WARNING)
    return True
