# learning/: from glove and tracker streams to task models (one library per folder).
#   hmm/        HMMs: algorithms, emissions, Baum-Welch training, model files, k-means
#   gestures/   glove features and online gesture spotting (Ogawara et al. §3)
#   grasps/     grasp recognition from fingertip-tracker streams (Ekvall & Kragic §IV.A)
#   tasks/      rough task model, abstraction, merging demonstrations
#   session/    a demonstration session: streams in, task model out
#   behaviour/  contacts, DOF analysis, sub-skills (behaviour level)
add_subdirectory(hmm)
add_subdirectory(gestures)
add_subdirectory(grasps)
add_subdirectory(tasks)
add_subdirectory(session)
add_subdirectory(behaviour)
