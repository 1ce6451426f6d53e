"""
The bag layer: exact CDR, ``ros2msg`` schemas, a rosbag2-layout MCAP writer and reader.

Nothing here needs rclpy to be *initialised*; message classes and
``rclpy.serialization`` are imported only where a message object is turned
into bytes or back.  The writer itself works on serialized bytes.
"""

from floating_body_node.bag.errors import BagError

__all__ = ["BagError", "BagReader", "BagWriter", "message_definition", "serialize"]


def __getattr__(name: str):
    # Lazy re-exports keep ``import floating_body_node.bag`` free of mcap/rosidl imports.
    if name == "serialize":
        from floating_body_node.bag.cdr import serialize
        return serialize
    if name == "message_definition":
        from floating_body_node.bag.schema import message_definition
        return message_definition
    if name == "BagWriter":
        from floating_body_node.bag.writer import BagWriter
        return BagWriter
    if name == "BagReader":
        from floating_body_node.bag.reader import BagReader
        return BagReader
    raise AttributeError(name)
