"""The scenario layer: the TOML schema, reading, ``--set`` overrides, validation and the key
table.
"""
