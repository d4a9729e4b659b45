"""The model the engines step, independent of any engine: delay lines and saturation (eq. dyn), who follows
whom and the decide step, V2X links, mixed-traffic composition, recorded trajectories and delay histories,
the energy model (eq. energy_consumption), and the road networks (netconvert)."""
