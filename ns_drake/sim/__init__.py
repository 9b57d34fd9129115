"""The one simulation loop, its logs and result files, and the command line of the scripts."""
