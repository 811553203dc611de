"""When stock lerobot-record starts an episode, so that the twin's scripted person can reset the scene then.

lerobot-record announces each episode with `log_say(f"Recording episode {n}")`, which logs it at INFO level
before the episode's first step (and again for an episode being re-recorded). A handler on the root logger sees
that line; the twin follower then resets the scene at its next state read, which is the episode's first step.
This does not depend on how long lerobot-record pauses to save an episode (streaming encoding saves at once).
"""

import logging
import re
import threading

ANNOUNCEMENT = re.compile(r"^Recording episode \d+$")


class EpisodeAnnouncements(logging.Handler):
    """Counts lerobot-record's episode announcements; `take()` says whether one came since the last call."""

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self._lock = threading.Lock()
        self._pending = False
        self.seen = 0

    def emit(self, record: logging.LogRecord) -> None:
        if isinstance(record.msg, str) and ANNOUNCEMENT.match(record.getMessage()):
            with self._lock:
                self._pending = True
                self.seen += 1

    def take(self) -> bool:
        with self._lock:
            pending, self._pending = self._pending, False
            return pending

    def install(self) -> None:
        logging.getLogger().addHandler(self)

    def remove(self) -> None:
        logging.getLogger().removeHandler(self)
