/* The perceptual studies of experiments 2 and 4 (thesis 7.4-7.8) in jsPsych 8.
 *
 * study.js (written by the workflow's `study_folder` rule, fourdface.stages.study) defines
 * window.FOURDFACE_STUDY: the data set, its groups' trials in the design's shuffled order,
 * the rating questions and scales, the demographic choices and the example videos.
 *
 * Procedure (7.5): consent; demographics (Tables 7.7, 7.8; every question can be opted out
 * of); group assignment (?group=N, or rotating in the thesis's order: a JATOS batch-session
 * counter under JATOS, else a counter in this browser's storage); instructions; examples
 * of realistic and unrealistic sequences (not among the rated ones); then each trial: the
 * video and its 4-point Likert ratings on one page, the time on the trial recorded.
 *
 * Data: one CSV row per rating in FOURDFACE_STUDY.columns (what `fourdface ratings`
 * reads), downloaded at the end; under JATOS each trial's rows are appended to the result
 * data as they come (so unfinished participants leave their partial data, which the
 * analysis discards) and the study ends through jatos.endStudy.
 *
 * URL parameters: group=N, participant=ID, simulate=data-only|visual (jsPsych.simulate).
 */
"use strict";

(function () {
  const STUDY = window.FOURDFACE_STUDY;
  const params = new URLSearchParams(window.location.search);
  const OPT_OUT = STUDY.opt_out;
  let jsPsych = null;
  let underJatos = false;
  let consented = false;
  let headerSent = false;
  let appended = Promise.resolve(); // JATOS appends, in order
  const person = { participant: "", group: "", gender: "", age_range: "", nationality: "" };

  function loadJatos() {
    // JATOS serves jatos.js beside a study's files under /publix/; elsewhere there is none.
    return new Promise((resolve) => {
      if (!/\/publix\//.test(window.location.pathname)) {
        resolve(false);
        return;
      }
      const script = document.createElement("script");
      script.src = "jatos.js";
      script.onload = () => window.jatos.onLoad(() => resolve(true));
      script.onerror = () => resolve(false);
      document.head.appendChild(script);
    });
  }

  function counter(key) {
    try {
      const n = Number(window.localStorage.getItem(key) || 0);
      window.localStorage.setItem(key, String(n + 1));
      return n;
    } catch (error) {
      return Math.floor(Math.random() * STUDY.rotation.length);
    }
  }

  async function chooseGroup() {
    const asked = params.get("group");
    if (asked !== null) {
      if (!(asked in STUDY.groups)) {
        throw new Error(
          `?group=${asked}: this study has groups ${Object.keys(STUDY.groups).join(", ")}`
        );
      }
      return asked;
    }
    let n;
    if (underJatos && window.jatos.batchSession) {
      n = Number(window.jatos.batchSession.get("fourdface_next_group") || 0);
      try {
        await window.jatos.batchSession.set("fourdface_next_group", n + 1);
      } catch (error) {
        console.warn("JATOS batch session not updated", error);
      }
    } else {
      n = counter(`fourdface-${STUDY.dataset}-next-group`);
    }
    return String(STUDY.rotation[n % STUDY.rotation.length]);
  }

  function csvField(value) {
    const text = value === null || value === undefined ? "" : String(value);
    return /[",\n\r]/.test(text) ? `"${text.replace(/"/g, '""')}"` : text;
  }

  function csvLines(rows, header) {
    const lines = rows.map((row) => STUDY.columns.map((c) => csvField(row[c])).join(","));
    if (header) lines.unshift(STUDY.columns.join(","));
    return lines.length ? lines.join("\n") + "\n" : "";
  }

  function ratingRows(trialData) {
    // One row per question of a rating trial; ratings 1-4 (the plugin records 0-3).
    return Object.keys(trialData.response).map((question) => ({
      ...person,
      stimulus: trialData.stimulus,
      level: trialData.level,
      rating: trialData.response[question] === "" ? "" : trialData.response[question] + 1,
      seconds: (trialData.rt / 1000).toFixed(3),
      question: question,
      dataset: STUDY.dataset,
      experiment: trialData.experiment,
      position: trialData.position,
      n_trials: trialData.n_trials,
      video_seconds: trialData.video_seconds,
    }));
  }

  function videoHtml(trial) {
    const captions = {
      original_predicted: ["original", "predicted"],
      interaction: ["frontchannel", "backchannel"],
      interaction_predicted: ["original interaction (top)", "predicted backchannel (bottom)"],
    }[trial.layout];
    const caption = captions
      ? `<div class="fourdface-caption">${captions.map((c) => `<span>${c}</span>`).join("")}</div>`
      : "";
    return (
      `<video class="fourdface-stimulus" src="${trial.video}" data-stimulus="${trial.stimulus}" ` +
      `autoplay muted playsinline controls preload="auto"></video>${caption}`
    );
  }

  function ratingTrial(trial, nTrials) {
    const names = trial.questions;
    return {
      type: jsPsychSurveyLikert,
      preamble: videoHtml(trial),
      questions: names.map((name) => ({
        prompt: STUDY.questions[name].prompt,
        labels: STUDY.questions[name].labels,
        required: true,
        name: name,
      })),
      scale_width: 640,
      button_label: "Next",
      data: {
        task: "rate",
        stimulus: trial.stimulus,
        level: trial.level,
        experiment: trial.experiment,
        position: trial.position,
        n_trials: nTrials,
        video_seconds: trial.video_seconds,
      },
      simulation_options: {
        data: { rt: Math.round(1000 * (trial.video_seconds + 1 + 3 * Math.random())) },
      },
      on_finish: (data) => {
        if (underJatos) {
          const text = csvLines(ratingRows(data), !headerSent);
          headerSent = true;
          appended = appended.then(() => window.jatos.appendResultData(text));
        }
      },
    };
  }

  function textPage(html) {
    return `<div class="fourdface-text">${html}</div>`;
  }

  function timeline(group) {
    const trials = STUDY.groups[group];
    const videos = [...new Set([...trials.map((t) => t.video), ...STUDY.examples.map((e) => e.video)])];
    const consent = {
      type: jsPsychHtmlButtonResponse,
      stimulus: textPage(STUDY.texts.consent),
      choices: ["I agree to take part", "I do not agree"],
      data: { task: "consent" },
      simulation_options: { data: { response: 0 } },
      on_finish: (data) => {
        consented = data.response === 0;
        if (!consented) {
          jsPsych.abortExperiment(textPage("<p>Thank you. You did not consent, so no data was recorded; you can close this page.</p>"));
        }
      },
    };
    const choices = STUDY.demographics;
    const demographics = {
      type: jsPsychSurveyMultiChoice,
      preamble: textPage(STUDY.texts.demographics),
      questions: [
        { prompt: "Gender", name: "gender", options: [...choices.gender, OPT_OUT], required: true, horizontal: true },
        { prompt: "Age range", name: "age_range", options: [...choices.age_range, OPT_OUT], required: true, horizontal: true },
        { prompt: "Nationality", name: "nationality", options: [...choices.nationality, "Other", OPT_OUT], required: true, horizontal: true },
      ],
      button_label: "Continue",
      data: { task: "demographics" },
      on_finish: (data) => {
        for (const key of ["gender", "age_range", "nationality"]) person[key] = data.response[key];
      },
    };
    const instructions = {
      type: jsPsychInstructions,
      pages: STUDY.texts.instructions.map(textPage),
      show_clickable_nav: true,
      button_label_next: "Next",
      button_label_previous: "Back",
      data: { task: "instructions" },
    };
    const examples = STUDY.examples.map((example) => ({
      type: jsPsychVideoButtonResponse,
      stimulus: [example.video],
      prompt:
        `<p class="fourdface-example-label">Example: ${example.label}</p>` +
        `<p class="fourdface-text">${example.caption}</p>`,
      choices: ["Continue"],
      autoplay: true,
      controls: true,
      height: 360,
      response_allowed_while_playing: true,
      data: { task: "example", stimulus: example.video },
    }));
    const begin = {
      type: jsPsychHtmlButtonResponse,
      stimulus: textPage(STUDY.texts.begin.replace("{n}", String(trials.length))),
      choices: ["Start"],
      data: { task: "begin" },
    };
    return [
      { type: jsPsychPreload, video: videos, message: "Loading the videos...", data: { task: "preload" } },
      consent,
      demographics,
      instructions,
      ...examples,
      begin,
      ...trials.map((trial) => ratingTrial(trial, trials.length)),
    ];
  }

  function download(text, name) {
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([text], { type: "text/csv" }));
    link.download = name;
    link.textContent = name;
    return link;
  }

  async function finish() {
    if (!consented) return;
    const rows = jsPsych.data
      .get()
      .filter({ task: "rate" })
      .values()
      .flatMap(ratingRows);
    const csv = csvLines(rows, true);
    window.fourdfaceCSV = csv;
    const name = `fourdface_${STUDY.dataset}_group${person.group}_${person.participant}.csv`;
    if (underJatos) {
      await appended;
      await window.jatos.endStudy(true, `${rows.length} ratings`);
      return;
    }
    const display = jsPsych.getDisplayElement();
    const link = download(csv, name);
    display.innerHTML = textPage(
      "<p>Thank you for taking part. Your answers have been saved to a file:</p><p></p>"
    );
    display.querySelector("p:last-child").appendChild(link);
    link.click();
    window.fourdfaceDone = true;
  }

  async function start() {
    underJatos = await loadJatos();
    jsPsych = initJsPsych({ show_progress_bar: true, on_finish: finish });
    window.fourdfaceJsPsych = jsPsych;
    let group;
    try {
      group = await chooseGroup();
    } catch (error) {
      document.body.innerHTML = textPage(`<p>${error.message}</p>`);
      return;
    }
    person.group = group;
    person.participant =
      params.get("participant") ||
      (underJatos ? String(window.jatos.workerId) : jsPsych.randomization.randomID(12));
    jsPsych.data.addProperties({ participant: person.participant, group: group, dataset: STUDY.dataset });
    const mode = params.get("simulate");
    if (mode === "data-only" || mode === "visual") {
      await jsPsych.simulate(timeline(group), mode);
    } else {
      await jsPsych.run(timeline(group));
    }
  }

  window.addEventListener("load", start);
})();
