"""Meshcat extras: ligament lines, TCP traces, sliders on a warped clock."""
