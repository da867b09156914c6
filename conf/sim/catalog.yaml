# The 10 drug classes of DESIGN.md, in class-id order (class_id = index in this list).
# Dimensions are estimates of the real packages; a box is [length, width, height] with the narrower
# horizontal side <= 75 mm so it is graspable lying flat by the 85 mm stroke; a cylinder is [diameter, height].
# Colours are RGB 0-255: body (package ground), accent (stripes/band), text (printed name).
drugs:
  - {short: Yun, name: Yunnan Baiyao, shape: cylinder, size_mm: [35, 75], mass_kg: 0.060, friction: [0.5, 0.005, 0.001],
     body: [244, 243, 236], accent: [200, 40, 40], text: [170, 20, 20], cap: [236, 236, 230]}   # near-white hard case
  - {short: Amo, name: Amoxicillin, shape: box, size_mm: [95, 50, 20], mass_kg: 0.040, friction: [0.5, 0.005, 0.001],
     body: [250, 250, 250], accent: [30, 110, 190], text: [20, 60, 140]}
  - {short: Yin, name: Yinhuang, shape: box, size_mm: [115, 70, 40], mass_kg: 0.150, friction: [0.5, 0.005, 0.001],
     body: [246, 200, 40], accent: [200, 60, 20], text: [120, 30, 10]}
  - {short: Lia, name: Lianhua, shape: box, size_mm: [125, 70, 30], mass_kg: 0.080, friction: [0.5, 0.005, 0.001],
     body: [40, 150, 70], accent: [250, 220, 60], text: [255, 255, 255]}
  - {short: Ban, name: Band-Aid, shape: box, size_mm: [95, 60, 30], mass_kg: 0.045, friction: [0.5, 0.005, 0.001],
     body: [235, 225, 205], accent: [220, 30, 40], text: [30, 30, 30]}
  - {short: Hyd, name: Hydrotalcite, shape: box, size_mm: [110, 60, 25], mass_kg: 0.060, friction: [0.5, 0.005, 0.001],
     body: [60, 120, 210], accent: [255, 255, 255], text: [255, 255, 255]}
  - {short: Niu, name: Niuhuang, shape: cylinder, size_mm: [25, 50], mass_kg: 0.025, friction: [0.5, 0.005, 0.001],
     body: [150, 90, 40], accent: [230, 190, 60], text: [250, 230, 170], cap: [200, 160, 60]}   # small cylinder
  - {short: Ory, name: Oryzanol, shape: cylinder, size_mm: [40, 75], mass_kg: 0.080, friction: [0.5, 0.005, 0.001],
     body: [120, 60, 160], accent: [255, 255, 255], text: [255, 255, 255], cap: [240, 240, 240]}
  - {short: VE, name: Vitamin E, shape: cylinder, size_mm: [30, 55], mass_kg: 0.040, friction: [0.5, 0.005, 0.001],
     body: [240, 140, 30], accent: [120, 40, 10], text: [90, 30, 0], cap: [180, 100, 20]}        # small cylinder
  - {short: Cel, name: Celecoxib, shape: box, size_mm: [100, 55, 20], mass_kg: 0.040, friction: [0.5, 0.005, 0.001],
     body: [20, 160, 160], accent: [250, 250, 250], text: [250, 250, 250]}
