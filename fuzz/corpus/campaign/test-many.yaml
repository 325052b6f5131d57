name: many
matrix: {satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}
repetitions: 12
