"""Synthetic gonioreflectometer (bootstrap)."""
