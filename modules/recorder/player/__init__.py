"""`python -m modules.recorder.player`: the dataplayer (code in modules/recorder/playback.py)."""
