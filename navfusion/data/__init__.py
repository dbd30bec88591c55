"""Package data of navfusion (missions)."""
