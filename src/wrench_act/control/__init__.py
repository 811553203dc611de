"""Control laws shared by the twin and the real arm."""
