"""Offline tools on bags: wave bags (waves), replay, play."""
