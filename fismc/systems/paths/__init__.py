"""The paths `fismc.systems.simulate` dispatches a run to, one module each: fixed-step
(`fixed`), fused (`fused`), ``solve_ivp`` (`ivp`), discrete-time (`discrete`)."""
