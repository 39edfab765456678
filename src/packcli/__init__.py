"""packcli: compare powder packing measurements with packing models and find the missing physics."""

__version__ = "0.1.0"
