"""Measured data: the dataset format, effect catalogue, replay, synthetic data and
diagnosis (docs/model.md, docs/diagnosis.md)."""
