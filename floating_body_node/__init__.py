"""floating_body_node: real-time motions and crane loads of a floating vessel from measured waves."""

__version__ = "0.1.0"
