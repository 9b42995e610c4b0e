"""What the commands write: atomic files (io), figures and rerun recordings."""
