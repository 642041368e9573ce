"""Bring-up tools of pt_control: bag recording, replay, plotting and export."""
