"""The XLA flag the test suite adds to the experiments' (tests/conftest.py sets it before jax is
imported; no imports here, so conftest can read it first).

XLA's legacy CPU emitters (``--xla_cpu_use_fusion_emitters=false``) compile our programs in about
a third less backend time than XLA's default fusion emitters (measured on the quick
reproduction's programs: Greedy 6.5 -> 4.1 s, IQL 7.1 -> 4.4 s, DQN 18.3 -> 12.3 s), and most of
the suite's time is compiling. They give the same numbers here (Greedy, IQL and DQN records of
the quick reproduction identical but for the last bit of DQN's mean training curve), but they
are not what ``make reproduce`` compiles, and they run the env step about 12% slower, so the
experiments keep XLA's default; ``tests/learners/test_golden.py`` checks the golden numbers under
both. ``JAXLIDAR_TEST_XLA_EMITTERS=default`` runs the whole suite with XLA's default emitters.
"""

FLAG = "--xla_cpu_use_fusion_emitters=false"
