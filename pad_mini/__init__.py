"""pad-mini: a small, readable reproduction of Planning as Descent (PaD) on OGBench cube-single."""
from .fast import fast_or, is_fast
from .seeding import seed_everything

__all__ = ["Agent", "fast_or", "is_fast", "seed_everything"]


def __getattr__(name):  # lazy: importing pad_mini must not import mujoco or torch models
    if name == "Agent":
        from .agent import Agent
        return Agent
    raise AttributeError(name)
