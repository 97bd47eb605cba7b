"""fuzzapf: mobile-robot path planning with the dynamic fuzzy artificial potential field method."""

__version__ = "0.1.0"
