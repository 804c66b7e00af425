"""Recorder (datadumper) and player (dataplayer) of demonstrations in YARP's log layout."""
