"""Simulator pieces for ROVs running ArduSub: the AP_Motors6DOF mixer, an ArduSub-like
onboard controller, the battery, and the closed loop on the one 6-DOF vehicle model."""
