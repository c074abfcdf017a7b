type: charuco
squares_x: 14
squares_y: 10
square_size: 0.02
marker_size: 0.015
dictionary: DICT_4X4_100
