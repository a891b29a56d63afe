"""Software controllers that stand in for the bench DSP (numpy only, time passed in)."""
