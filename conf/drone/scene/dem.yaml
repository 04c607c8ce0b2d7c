# @package drone
# The thesis's simulation (Sec. 4.6): a DEM segment scaled into the hall (drone.terrain.scale, vertical_scale).
scene: dem
terrain: {source: dem}
