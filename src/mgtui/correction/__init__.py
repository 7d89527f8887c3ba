"""Fitting correction models to gathered points."""
