name: x
duration: .nan
operator: { model: constant, constant: [1, 0, 0] }
vehicle: { initial: { position: [0, 0, 1] } }
