"""The live view: the graph in Foxglove over its WebSocket protocol, with a 3D scene."""
