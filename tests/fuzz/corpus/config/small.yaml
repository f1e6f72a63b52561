network: {feeder: ieee69}
algorithm: {name: sac}
agent: {hidden: [8, 8], batch_size: 4, buffer_size: 8}
