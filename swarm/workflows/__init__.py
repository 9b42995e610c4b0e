"""One workflow per command: a parsed scenario in, a result with to_json(), text() and
write(out_dir) out (the WorkflowResult protocol of swarm.workflows.result). The CLI modules
only parse arguments and call these.

    run.run_scenario(sc)                    -> RunResult             (swarm run)
    design.run_design(sc)                   -> DesignRun             (swarm design)
    optimize.optimize(sc)                   -> OptimizeResult        (swarm optimize)
    analyze.bifurcation(eps)                -> BifurcationAnalysis   (swarm analyze bifurcation)
    analyze.phase_diagram(sc)               -> PhaseDiagramAnalysis  (swarm analyze phase-diagram)
    analyze.curvature(sc)                   -> CurvatureAnalysis     (swarm analyze curvature)
    inspect.inspect_recording(path)         -> RecordingSummary      (swarm inspect)
    bench.bench(...)                        -> BenchResult           (swarm bench)
    catalog.shipped_text(), validation_text(sc, path)                (swarm list, swarm validate)

Every engine call inside them receives the scenario's Settings unchanged (device and
threads may be overridden by the command's options)."""
