"""Laboratory tests on samples: uniaxial compression, direct tension, Brazilian, biaxial
(``lab``, ``runner``, scenario ``schema``) and the bonded-pair envelope (``bonded_pair``)."""
