"""Devices behind small protocols: the simulator now, the MG400 client and cameras later."""
