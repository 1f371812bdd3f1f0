"""Bus I/O for the bridge: the only package that imports python-can.

python-can's interface registry imports a vendor driver (kvaser, pcan, socketcan, ...) only when a
bus of that interface is opened, so nothing here loads a driver the settings did not choose.
"""
