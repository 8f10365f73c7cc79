motion: {kind: [
