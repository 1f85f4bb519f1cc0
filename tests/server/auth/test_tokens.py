from __future__ import annotations

from datetime import timedelta

import pytest

from forkful.errors import ForkfulError, PermissionDeniedError, RateLimitedError
from forkful.server.auth.tokens import (
    FailureLimiter,
    TokenInfo,
    hash_token,
    new_token,
    parse_duration,
)


def test_tokens_are_random_and_hashed() -> None:
    a, b = new_token(), new_token()
    assert a != b and a.startswith("fk_") and len(a) > 40
    assert hash_token(a) == hash_token(a) != hash_token(b) and len(hash_token(a)) == 64


@pytest.mark.parametrize(("text", "seconds"), [("90s", 90), ("30m", 1800), ("8h", 28800),
                                               ("2d", 172800), ("1.5h", 5400)])
def test_durations(text: str, seconds: int) -> None:
    assert parse_duration(text) == timedelta(seconds=seconds)


@pytest.mark.parametrize("text", ["", "8", "soon", "-1h", "0s", "3w"])
def test_bad_durations_name_the_form(text: str) -> None:
    with pytest.raises(ForkfulError, match="90s, 30m, 8h or 2d"):
        parse_duration(text)


def test_limiter_counts_per_client_in_a_window() -> None:
    now = [100.0]
    limiter = FailureLimiter(limit=3, window_s=0.2, clock=lambda: now[0])
    for _ in range(3):
        limiter.check("a")
        limiter.fail("a")
    with pytest.raises(RateLimitedError):
        limiter.check("a")
    limiter.check("b")  # another client is unaffected
    now[0] += 0.25
    limiter.check("a")  # the window has passed


def test_scopes() -> None:
    labeler = TokenInfo(1, "labeler", 7, None)
    labeler.require_session(7)
    with pytest.raises(PermissionDeniedError, match="for session 7, not 8"):
        labeler.require_session(8)
    with pytest.raises(PermissionDeniedError, match="admin"):
        labeler.require_admin()
    TokenInfo(2, "admin", None, None).require_session(8)
