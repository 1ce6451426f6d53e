"""Offline tools on bags: replay (and waves, play)."""
