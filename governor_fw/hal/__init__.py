"""Interrupt-style drivers: CAN controller, A/D, D/A, DI/DO, frequency
capture, the input process image and the hand-written frame codec. Only
this package touches the bus."""
