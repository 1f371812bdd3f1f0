"""The CAN gateway bridge (issue 17): plans to vehicles, telemetry back.

The modules here are pure: the DBC codec, the plan-transfer and streaming state machines, telemetry.
They take and return :class:`~worksite_engine.bridge.frames.CanFrame` values and never touch a bus.
Bus I/O (python-can) lives in :mod:`worksite_engine.bridge.bus`, the only place that imports ``can``.
"""
