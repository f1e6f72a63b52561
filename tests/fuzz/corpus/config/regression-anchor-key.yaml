network: {feeder:me: sac}
agent: {&hidden: [8, 8me: ], batÿarzs_ffer_siz%: 8}
