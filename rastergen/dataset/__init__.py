"""Frames to files on disk: manifest, label key, previews (stage ``dataset``); see DESIGN.md."""
