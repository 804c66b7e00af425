"""Operator tools on a live system: `cgda console` (yarp rpc with completion), `echo`, `hz`, `pub`."""
