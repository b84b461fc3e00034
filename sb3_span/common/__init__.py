"""sb3-span subpackage."""
