"""Controllers (one compiled kernel), the controller's poppet model, actuation
statistics and the closed-loop bench experiments (docs/control.md)."""
