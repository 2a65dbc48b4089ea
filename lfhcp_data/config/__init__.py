"""Configuration: one strict pydantic model per stage, loaded from a pipeline TOML with --set overrides."""
