"""Planning layer (thesis section 3.3.2): viewpoint grid and multi-agent coverage paths (pure Python)."""
