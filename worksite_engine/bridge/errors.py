"""The bridge's errors: a small hierarchy under the engine's, so the CLI and service report them as input errors."""

from __future__ import annotations

from worksite_engine.errors import WorksiteError, WorksiteInputError


class BridgeError(WorksiteError):
    """Base of every error the bridge raises on purpose."""


class SignalRangeError(WorksiteInputError, BridgeError):
    """A value does not fit its DBC signal (range or scaling); the message names the signal and its limits."""


class FrameError(BridgeError):
    """A frame off the bus is not one of ours, or fails its CRC or checksum; it is dropped, never acted on."""


class BusSettingsError(WorksiteInputError, BridgeError):
    """The bus settings (interface, channel, bitrate) cannot open a bus."""


class KeyFileError(WorksiteInputError, BridgeError):
    """A vehicle key file is missing or does not hold a usable key."""
