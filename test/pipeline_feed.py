"""Feed a pipeline ``wave_elevation`` messages the way the node does (a test helper): bytes decoded, one sample."""

from __future__ import annotations

from floating_body_node.bag.cdr import serialize


def feed(pipe, msg, arrival_ns: int | None = None, predictions: bool = True) -> list:
    """
    Give ``pipe`` one ``wave_elevation`` message (or its CDR bytes): the messages the node would publish.

    As the node's callback: :meth:`~floating_body_node.node.pipeline.VesselPipeline.decode_elevation`
    of the bytes, then ``on_sample``; with ``predictions``, the prediction due after it too.
    """
    data = bytes(msg) if isinstance(msg, (bytes, bytearray, memoryview)) else serialize(msg)
    sample = pipe.decode_elevation(data, arrival_ns)
    if sample is None:
        return []
    t_ns, z, frame, x, y = sample
    out = pipe.on_sample(t_ns, z, frame, arrival_ns, position=(x, y))
    return out + pipe.take_prediction() if predictions else out
