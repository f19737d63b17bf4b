"""SessionOwner: the one owner rule of the FPGA link's endpoint and the soft FPGA's PWM input."""

import pytest

from hil_adapter_bridge.link.session import SessionOwner

A, B = ("127.0.0.1", 1000), ("127.0.0.1", 2000)
S = 1_000_000_000


def test_a_learned_owner_refuses_others_until_silent_past_the_timeout():
    s = SessionOwner(learn=True, timeout_ns=3 * S)
    assert s.admits(A, 0) and s.take(A) == (True, False)
    s.heard(0)
    assert not s.admits(B, 3 * S) and s.admits(A, 3 * S)   # 3 s of silence: not yet
    assert s.admits(B, 3 * S + 1) and s.take(B) == (True, True)
    s.heard(3 * S + 1)
    assert s.owner == B and not s.admits(A, 4 * S)


def test_release_opens_the_session_at_once_and_timeout_zero_never_does():
    s = SessionOwner(learn=True, timeout_ns=0)
    s.take(A)
    s.heard(0)
    assert not s.admits(B, 10**15)
    s.release()
    assert s.admits(B, 0) and s.take(B) == (True, True) and not s.admits(A, 0)
    s.release()
    assert s.take(B) == (True, False)                      # the same owner again: a new session, no change


def test_a_fixed_owner_is_never_replaced():
    s = SessionOwner(A, learn=False, timeout_ns=S)
    s.release()
    assert not s.admits(B, 10**15) and s.admits(A, 10**15) and s.take(A) == (False, False)


def test_a_negative_timeout_is_refused():
    with pytest.raises(ValueError, match="timeout_ns"):
        SessionOwner(learn=True, timeout_ns=-1)
