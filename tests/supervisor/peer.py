"""The peer implementation, libFAUDES (the ``faudes`` package on PyPI), for the tests: the
module skips where it is missing; the bridge is the core's (:mod:`supervisor.libfaudes`)."""

from __future__ import annotations

import pytest

from supervisor.libfaudes import from_faudes, lift, to_faudes

faudes = pytest.importorskip("faudes")
faudes.StateNamesOff()  # the peer then leaves composed states unnamed, as we do

__all__ = ["faudes", "from_faudes", "lift", "to_faudes"]
