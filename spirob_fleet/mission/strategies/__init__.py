"""The paper's grasping strategies as mission behaviours (imported by the builder, which registers them)."""
