"""Datagram framing: ``MD5(payload)`` (16 raw bytes) followed by ``payload``.

MD5 here detects corruption only; it authenticates nothing (anyone on the mesh can frame a valid
datagram). Every node frames through a framing object obtained from :func:`make_framing`, so an
authenticated framing (a keyed HMAC with replay protection, negotiated by configuration) can be added
as another class with the same two methods without touching the nodes.
"""
import hashlib

DIGEST_SIZE = 16
#: Every datagram of the protocol fits in this (the original GCS's socket receive buffer).
MAX_DATAGRAM = 1024


class FramingError(ValueError):
    """A datagram that cannot be accepted: too short, or its digest does not match its payload."""


class Md5Framing(object):
    """The original system's framing (unkeyed MD5 digest in front of the payload)."""

    name = 'md5'
    overhead = DIGEST_SIZE

    def pack(self, payload):
        """Return the datagram for ``payload`` (bytes)."""
        payload = bytes(payload)
        return hashlib.md5(payload).digest() + payload

    def unpack(self, datagram):
        """Return the payload of ``datagram``; raise :class:`FramingError` if it is short or corrupt."""
        if datagram is None:
            raise FramingError('no datagram')
        datagram = bytes(datagram)
        if len(datagram) <= DIGEST_SIZE:
            raise FramingError('datagram of %d bytes is too short: it must be longer than the %d-byte digest'
                               % (len(datagram), DIGEST_SIZE))
        digest, payload = datagram[:DIGEST_SIZE], datagram[DIGEST_SIZE:]
        if hashlib.md5(payload).digest() != digest:
            raise FramingError('digest mismatch in a datagram of %d bytes (corrupt or not a Pegasus datagram)'
                               % len(datagram))
        return payload


_FRAMINGS = {'md5': Md5Framing}


def make_framing(name='md5', **options):
    """Return the framing called ``name`` (from a node's configuration); ``md5`` is the original's."""
    try:
        cls = _FRAMINGS[name]
    except KeyError:
        raise ValueError('unknown framing %r (known: %s)' % (name, ', '.join(sorted(_FRAMINGS))))
    return cls(**options)
