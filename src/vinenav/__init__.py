"""vinenav: local motion planner for vineyard rows."""

__version__ = "0.1.0"
