"""The plant: orifice and relief laws, the four-bar, the circuit kernel, sensors
and the open-loop bench (docs/model.md)."""
