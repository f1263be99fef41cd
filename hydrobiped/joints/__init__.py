"""The hydraulic joint as a MuJoCo plug-in: ``attach`` any hinge of any model
(docs/api.md)."""
