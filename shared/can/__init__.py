"""What both ends of a CAN bus share: the iPOS object dictionary and units (`ipos`), so the
controller manager and the emulated drives never import each other."""
