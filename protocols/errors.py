"""The one error every decoder in protocols/ raises on malformed input."""


class ProtocolError(ValueError):
    """Bytes that do not decode: wrong length, unknown type, out-of-range field, bad checksum.

    The message names what was wrong. Decoders raise this and nothing else on garbage, so a link
    can count and drop a bad packet without catching anything broader.
    """
