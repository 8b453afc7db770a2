"""The cell as pictures: link spherocylinders and zones from measured joints, pure numpy."""
