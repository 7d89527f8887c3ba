"""Synthetic board images and sub-pixel dot detection (pixels live only here)."""
