# The MuJoCo cell (sim_datagen.cell.CellParams). World origin: centre of the tray floor's top surface.
catalog: null                 # path to a catalog yaml; null = conf/sim/catalog.yaml
tray_size_m: [0.46, 0.34]     # inner floor of the sorting tray
tray_wall_height_m: 0.04
tray_wall_thickness_m: 0.01
tray_floor_thickness_m: 0.01
camera_height_m: 0.65         # fixed top-down camera above the tray floor (eye-to-hand)
width: 640                    # RealSense D435 colour stream
height: 480
fx: 615.0
fy: 615.0
cx: 320.0
cy: 240.0
timestep: 0.002               # REFERENCE.md measured contact settings (implicitfast, elliptic cone)
impratio: 10.0
object_condim: 6
shadow_size: 1024
