"""Tables and figures from result data; nothing here recomputes a result."""
