"""Dobot MG400 over TCP/IP: the wire protocol, the client and a fake controller for tests."""
