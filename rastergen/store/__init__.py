"""Prepared scenes (docs/store.md): ``container`` (one entry file: JSON header,
zstandard frames, checksums, atomic write), ``prepared`` (a scene to and from an entry)
and ``cache`` (the content-addressed scene cache: keys, lock, size cap)."""
