"""Pure computation (no file I/O, no plotting): geometry, splits, selection rules."""
