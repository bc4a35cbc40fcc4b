"""Foxglove: the cell's messages as its well-known schemas (`views`), and a live
WebSocket server to show them (`LiveServer`); MCAP recordings take the same views
(`bridge.recording.Recorder.view`).
"""

from bridge.foxglove.live import DEFAULT_PORT, LiveServer

__all__ = ["DEFAULT_PORT", "LiveServer"]
