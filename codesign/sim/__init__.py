"""Where a design is simulated: the MuJoCo model, the batched acquisition and the robot's noise."""
