"""Audio playback whose clock drives the playhead (see player.py)."""

from viseme_editor.services.playback.player import *  # noqa: F401,F403
from viseme_editor.services.playback.player import create_player, default_device  # noqa: F401
