import os

import pytest

from pad_mini.fast import fast_or, is_fast


def test_fast_mode_is_on_under_ci():
    """CI sets CI=true: the tests and notebooks must really run in fast mode there."""
    if os.environ.get("CI"):
        assert is_fast()
        assert fast_or(10_000, 3) == 3
    else:
        pytest.skip("not running under CI")


def test_switch_reads_both_variables(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    monkeypatch.delenv("PAD_MINI_FAST", raising=False)
    assert not is_fast() and fast_or(1, 2) == 1
    monkeypatch.setenv("PAD_MINI_FAST", "1")
    assert is_fast() and fast_or(1, 2) == 2
    monkeypatch.setenv("PAD_MINI_FAST", "0")
    assert not is_fast()
    monkeypatch.setenv("CI", "true")
    assert is_fast()
