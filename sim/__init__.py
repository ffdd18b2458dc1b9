"""needsbot simulation: cart-pole (Gymnasium and native C engines), the
PyBullet quadruped, and the SITL bridge."""
