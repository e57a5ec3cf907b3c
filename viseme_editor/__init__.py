"""Viseme Editor: the lip-sync application built on `solver`."""

__version__ = "0.1.0"
