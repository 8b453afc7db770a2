"""What an operator sees and commands: the cell state snapshot, the commands adapter, the control lease."""
