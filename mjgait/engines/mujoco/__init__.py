"""The walker in MuJoCo: model (MJCF built from the parameters), controller (gait events), engine."""
