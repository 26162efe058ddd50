"""Policies behind one interface: expert, clap, rvt2 baseline."""
