"""Where a design is read out: the softmax readout on time-multiplexed sensor data (offline, real time)."""
