"""Reproduction cases, each named after the paper's claim it checks, each with a settings
dataclass, ``run()`` and ``report()``."""
