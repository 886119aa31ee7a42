"""Default assets (the fish bundle) and synthetic footage with known ground truth."""
