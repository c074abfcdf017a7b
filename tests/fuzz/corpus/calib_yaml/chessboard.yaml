type: chessboard
squares_x: 9
squares_y: 6
square_size: 0.025
