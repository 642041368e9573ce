"""Bring-up of pt_control: the paper's parameter files, launch files and the demo runner."""
