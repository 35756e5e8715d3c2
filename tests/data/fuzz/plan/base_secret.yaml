base: ../secret.xml
faults: {kinds: [leak]}
