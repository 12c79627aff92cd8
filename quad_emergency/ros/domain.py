"""Reserve a ROS_DOMAIN_ID for one test session by holding a localhost TCP port as a lock.

The idea of ``domain_coordinator`` (launch_testing_ros), with its port base, so that sessions
using either never share a domain: domain ``d`` is taken while someone has port
``22119 + d`` bound on 127.0.0.1; the operating system frees the port when the holder exits,
even on a crash.

Valid domains for Fast DDS on localhost: the RTPS ports are ``7400 + 250 d + {0, 1, 10, 11} +
2 p`` (participant id ``p``), so ``d <= 232`` fits 16-bit ports, and on Linux domains 0-101
and 215-232 stay clear of the ephemeral port range (32768-60999) a random client socket could
hold. Domain 0 is everyone's default and is left out.
"""

import random
import socket

#: Lock port of domain ``d``: ``LOCK_PORT_BASE + d`` (domain_coordinator's base).
LOCK_PORT_BASE = 22119
#: Domains handed out: clear of Linux's ephemeral ports, without the default domain 0.
DOMAIN_IDS = tuple(range(1, 102)) + tuple(range(215, 233))


class DomainLock:
    """A reserved ROS_DOMAIN_ID; :meth:`release` (or leaving the ``with``) frees it."""

    def __init__(self, domain_id, sock):
        self.domain_id = domain_id
        self._socket = sock

    def release(self):
        """Free the domain for other sessions (idempotent)."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def reserve_domain_id(candidates=DOMAIN_IDS, rng=None):
    """Return ``(domain_id, lock)`` for a domain no other session on this host holds.

    Candidates are tried in random order (fewer collisions between sessions starting
    together); the lock holds port ``LOCK_PORT_BASE + domain_id`` until released.

    Raises
    ------
    RuntimeError
        If every candidate domain is taken.
    """
    order = list(candidates)
    (rng or random.Random()).shuffle(order)
    for domain_id in order:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.bind(('127.0.0.1', LOCK_PORT_BASE + domain_id))
        except OSError:
            sock.close()
            continue
        return domain_id, DomainLock(domain_id, sock)
    raise RuntimeError(f'no free ROS domain id among {len(order)} candidates '
                       f'(lock ports {LOCK_PORT_BASE}+id are all bound)')
