"""Test configuration: hypothesis without per-example deadlines (CI machines vary in speed;
the suite measures behaviour, never time)."""

from hypothesis import settings

settings.register_profile("fibersct", deadline=None)
settings.load_profile("fibersct")
