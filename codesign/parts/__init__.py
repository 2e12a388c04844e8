"""Real parts: silicone pads, friction brakes, ligament springs and the mapping of a design onto them."""
