"""Laboratory tests run on samples: uniaxial compression, tension, Brazilian, biaxial, bonded pair."""
