"""Open-world presets (TOML files with a [sumo] table); see docs/open-world.md."""
