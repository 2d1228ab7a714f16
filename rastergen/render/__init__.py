"""Rendering (stage ``render``): headless OpenGL on EGL."""
