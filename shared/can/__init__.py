"""What both ends of a CAN bus share, so the controller manager and the emulated drives never import
each other: the iPOS object dictionary and units (`ipos`), the emulated iPOS drives and CUI encoders
(`emulated`) and python-can's `zenoh` interface, a CAN bus across processes and hosts (`zenoh_bus`)."""
