"""hydrobiped: hydraulic direct-drive biped simulation."""

__version__ = "0.1.0"
