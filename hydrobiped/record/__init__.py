"""Presentation: Rerun recordings, their review, plots and the live viewer
(docs/recording.md)."""
