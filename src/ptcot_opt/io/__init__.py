"""Files: scenario TOML, DAIDALUS ``.daa``, and the JSON helper."""
