"""MuJoCo Gymnasium environments (ladder climbing, flat-ground walking). Not built yet: see the environments issue."""
