"""A physics twin of a bimanual FR3 lab.

Two FR3 arms with Franka Hands in MuJoCo, a table and the paper's four real-world tasks,
speaking franka_ros2's topics and actions over Cyclone DDS. It stands in for "franka_ros2 +
two FR3s + a motion-capture system", so it shares no code with the Rust stack it is tested
against: everything here is written from the FR3's published parameters and franka_ros2's
interface.
"""

__version__ = "0.1.0"
