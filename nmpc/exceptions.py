"""Exceptions raised by the NMPC package."""

from __future__ import annotations


class NMPCError(Exception):
    """Base class of the errors raised by :mod:`nmpc`."""


class ConfigError(NMPCError, ValueError):
    """A configuration file or value is invalid; the message names the field."""


class InvalidStateError(NMPCError, ValueError):
    """The measured state handed to the controller is not finite or has the wrong shape."""
