"""The operator panel's web side: an aiohttp server and its page (no ROS import)."""
