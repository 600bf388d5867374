"""Tasks, one module each, written in the paper's terms."""
