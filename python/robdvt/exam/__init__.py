"""The exam workflow: commanding the controller through the phases of a DVT exam."""
