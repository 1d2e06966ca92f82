"""The built-in scenes (TOML), listed by ``cfpeek scenes``; see :mod:`macro.scene`."""
