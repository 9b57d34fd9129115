"""The control laws, one module each, on the shared TaskSpaceController skeleton."""
