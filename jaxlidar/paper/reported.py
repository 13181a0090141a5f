"""The numbers the paper reports (Tables I-III, Figs. 1-2), transcribed for side-by-side tables.

Values are coverage in percent, (mean, std) over 5 seeds.
"""

TABLE_I = {  # by obstacle count; "overall" is over all K
    "greedy": {1: (56.2, 27.0), 2: (72.6, 28.3), 4: (67.9, 29.8), "overall": (65.6, 29.2)},
    "iql": {1: (89.3, 12.1), 2: (92.2, 7.3), 4: (87.0, 12.2), "overall": (89.5, 11.0)},
    "dqn_map": {1: (64.9, 17.0), 2: (65.6, 20.9), 4: (54.3, 12.7), "overall": (61.6, 18.0)},
    "dqn_zero_shot": {1: (55.3, 18.3), 2: (55.5, 21.5), 4: (62.8, 20.5), "overall": (57.9, 20.5)},
}

TABLE_II = {  # by K, averaged over the three fixed maps
    "greedy": {
        1: (33.3, 23.5),
        2: (37.8, 13.3),
        3: (86.1, 6.0),
        4: (77.1, 18.9),
        5: (93.5, 1.2),
        "average": (65.6, 29.2),
    },
    "iql": {1: (69.0, 6.2), 2: (90.4, 3.4), 3: (94.7, 1.5), 4: (96.9, 0.9), 5: (96.5, 1.2), "average": (89.5, 11.0)},
    "dqn_map": {
        1: (40.6, 7.8),
        2: (50.6, 10.1),
        3: (59.9, 11.6),
        4: (73.1, 3.9),
        5: (83.8, 10.6),
        "average": (61.6, 18.0),
    },
}

TABLE_III = {  # by K
    "iql": TABLE_II["iql"],
    "dqn_map": TABLE_II["dqn_map"],
    "dqn_zero_shot": {
        1: (33.1, 6.3),
        2: (54.9, 15.5),
        3: (67.3, 0.7),
        4: (55.1, 21.8),
        5: (78.9, 13.3),
        "average": (57.9, 20.5),
    },
}

FIG1_BEST_COVERAGE = 68.03  # 1 obstacle, 1 LiDAR (IQL)
FIG2_BEST_COVERAGE = 97.06  # 4 obstacles, 4 LiDARs (IQL)
