"""The one error every decoder in protocols/ raises on malformed input."""


class ProtocolError(ValueError):
    """Bytes that do not decode: wrong length, unknown type, out-of-range field, bad checksum.

    The message names what was wrong; `reason` is a short key a link counts it under (the
    camera stream's `bad_magic`, `truncated`, ...; "malformed" where a decoder gives none).
    Decoders raise this and nothing else on garbage, so a link can count and drop a bad packet
    without catching anything broader.
    """

    def __init__(self, message: str, reason: str = "malformed") -> None:
        super().__init__(message)
        self.reason = reason
